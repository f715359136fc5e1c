"""Planner integration of Ch. VI §6.4–6.5: dynamics checker, Eq. 6.6 edge cost, and ``pfs_dynamic``.

* checker ``dynamics`` — rejects the transitions the feasibility classifier
  predicts infeasible (reason ``dynamics``); one batched prediction per
  expansion, run last (``cost_rank`` 10). It attaches to each child its
  edge's prediction (:data:`EDGE_DYNAMICS`: probability, objective and the
  CoM state the edge ends in).
* edge cost ``dynamics`` — Eq. 6.6, ``Δg = w_xy d + w_s + w_dyn d_dyn``
  (terms ``distance``, ``step``, ``dynamics``; 1, 3, 0.1 in §6.7): ``d`` is
  the XY distance the mean position of the contacting end effectors
  travels, ``d_dyn`` the predicted objective (read from the checker's
  :data:`EDGE_DYNAMICS`, or predicted here in one batch and attached).
* planner ``pfs_dynamic`` — PFS whose states carry a CoM state (the core's
  :data:`~clamber.model.extensions.COM_STATE`, attached to each child from its
  edge's prediction by :meth:`PfsDynamic.annotate`), so the next expansion's
  inputs start from there (plain PFS with the checker predicts every
  transition from rest); after the search, the whole
  contact sequence of each anytime solution is optimized, latest first,
  until one is dynamically feasible (§6.7); that plan gets ``balance:
  dynamic``, its ``dynamics`` block, and each stance's ``com`` and
  ``com_velocity`` from the optimized trajectory (the :data:`COM_STATE` of its
  states, written by the plan document). Use it with
  ``experiment=ch6_dynamic`` (see ``docs/plugins/dynamics.md``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any, Callable, Sequence

import numpy as np

from clamber.builtin.pfs import Pfs, PfsConfig
from clamber.errors import InputError
from clamber.interfaces import (
    EdgeCost,
    FeasibilityChecker,
    PlanOutcome,
    PlanStep,
    SearchLimits,
    Solution,
    StrategyConfig,
)
from clamber.interfaces.options import option
from clamber.model.extensions import COM_STATE, CentroidalState, StateExtension
from clamber.model.types import ActionType, Stance, State, Transition
from clamber.physics.centroidal import DynamicsResult, OptimizerSettings, dynamics_document

from clamber_dynamics.model import LearnedDynamics
from clamber_dynamics.sequence import sequence_problem


@dataclass(frozen=True, eq=False)
class EdgePrediction:
    """What the learned model predicted for the edge into a state.

    P(feasible), the objective ``d_dyn`` (≥ 0, Eqs. 6.4–6.5) and the CoM
    position (m) and velocity (m/s, world frame) the edge ends in.
    """

    probability: float
    objective: float
    com: np.ndarray
    com_velocity: np.ndarray


def _prediction_block(values: Sequence[EdgePrediction | None]) -> dict[str, list[float | None]]:
    edges = values[1:]
    return {"probability": [None if v is None else v.probability for v in edges],
            "objective": [None if v is None else v.objective for v in edges]}


EDGE_DYNAMICS: StateExtension[EdgePrediction] = StateExtension(
    "dynamics_prediction", EdgePrediction,
    "the learned model's P(feasible), objective d_dyn (Eqs. 6.4-6.5) and final CoM state of the edge into "
    "this state",
    plan_block=_prediction_block)


@dataclass
class DynamicsCheckerConfig(StrategyConfig):
    """Options of checker ``dynamics``.

    Attributes
    ----------
    models
        Folder of the trained models; ``None``: the ones shipped for the robot.
    threshold
        Feasible when the classifier's probability is at least this.
    threads
        torch intra-op threads (process-wide; 0 leaves torch's default).
    """

    name: str = "dynamics"
    models: str | None = None
    threshold: float = option(0.5, ge=0, le=1)
    threads: int = option(1, ge=0)


def _predict_into(model: LearnedDynamics, transitions: Sequence[Transition]) -> np.ndarray:
    """Predict a batch; attach each edge's prediction to its child (:data:`EDGE_DYNAMICS`)."""
    predictions = model.predict(transitions)
    probability, objective = predictions.probability.tolist(), predictions.objective.tolist()
    for i, t in enumerate(transitions):
        t.child.attach(EDGE_DYNAMICS, EdgePrediction(probability[i], objective[i], predictions.com[i],
                                                     predictions.com_velocity[i]))
    return predictions.feasible


class DynamicsChecker(FeasibilityChecker):
    """Rejects transitions the learned classifier predicts dynamically infeasible (§6.6)."""

    Config = DynamicsCheckerConfig
    cost_rank = 10.0
    reasons = ("dynamics",)
    extensions = (EDGE_DYNAMICS,)

    def __init__(self, config: DynamicsCheckerConfig, context: Any) -> None:
        super().__init__(config, context)
        self.model = LearnedDynamics(context.robot, config.models, config.threshold, config.threads)

    def reject(self, transitions: Sequence[Transition]) -> list[str | None]:
        if not transitions:
            return []
        feasible = _predict_into(self.model, transitions)
        return [None if ok else "dynamics" for ok in feasible]


@dataclass
class DynamicsCostConfig(StrategyConfig):
    """Weights of Eq. 6.6 (§6.7: w_xy = 1, w_s = 3, w_dyn = 0.1) and the model folder (``None``: shipped)."""

    name: str = "dynamics"
    w_xy: float = option(1.0, ge=0)
    w_step: float = option(3.0, ge=0)
    w_dyn: float = option(0.1, ge=0)
    models: str | None = None


class DynamicsCost(EdgeCost):
    """Eq. 6.6: terms ``distance`` (w_xy d), ``step`` (w_s) and ``dynamics`` (w_dyn d_dyn)."""

    Config = DynamicsCostConfig
    extensions = (EDGE_DYNAMICS,)

    def __init__(self, config: DynamicsCostConfig, context: Any) -> None:
        super().__init__(config, context)
        self._model: LearnedDynamics | None = None

    def terms(self, transitions: Sequence[Transition]) -> dict[str, np.ndarray]:
        config: DynamicsCostConfig = self.config  # type: ignore[assignment]
        missing = [t for t in transitions if t.child.get(EDGE_DYNAMICS) is None]
        if missing:
            if self._model is None:
                self._model = LearnedDynamics(self.context.robot, config.models)
            _predict_into(self._model, missing)
        parents: dict[int, tuple[float, float]] = {}
        moved = np.empty((len(transitions), 2))
        for i, t in enumerate(transitions):
            start = parents.get(id(t.parent))
            if start is None:
                start = parents[id(t.parent)] = _mean_xy(t.parent.stance)
            end = _mean_xy(t.child.stance)
            moved[i] = end[0] - start[0], end[1] - start[1]
        d = np.sqrt(np.einsum("ij,ij->i", moved, moved))
        d_dyn = np.array([t.child.get(EDGE_DYNAMICS).objective for t in transitions])  # type: ignore[union-attr]
        return {"distance": config.w_xy * d, "step": np.full(len(transitions), config.w_step),
                "dynamics": config.w_dyn * np.maximum(d_dyn, 0.0)}


def _mean_xy(stance: Stance) -> tuple[float, float]:
    """Mean XY position of a stance's contacts (summed in stance order, as ``np.mean`` over them)."""
    x = y = 0.0
    for contact in stance:
        position = contact.position
        x += float(position[0])
        y += float(position[1])
    return x / len(stance), y / len(stance)


@dataclass
class PfsDynamicConfig(PfsConfig):
    """Options of ``pfs_dynamic``.

    Attributes
    ----------
    optimize
        Run the whole-sequence dynamics optimization after the search (else
        the plan is the search's, with no CoM states, and claims no balance
        it has not checked: status ``no_plan``).
    max_sequences
        At most this many anytime solutions are optimized (latest first); 0: all.
    optimize_share
        Share of ``time_limit`` kept for the whole-sequence optimization: the
        search stops at ``(1 − optimize_share) · time_limit`` and the
        optimizations stop at ``time_limit`` (the clock of the command), so the
        limit holds for the whole plan. A search that ends earlier leaves the
        optimization all the time left.
    certify_found
        Certify each anytime solution's whole sequence as soon as it is found
        (the search paused meanwhile), until one is dynamically feasible: one
        convex solve each, which decides feasibility exactly (the only
        non-convex term of §6.3 defines ``k`` and constrains nothing:
        :meth:`~clamber.physics.centroidal.CentroidalProblem.certify`). Records when the first dynamically
        feasible contact sequence was known (``stats.first_feasible``, the
        Fig. 6.8 time); the plan is still the result of the full optimization
        after the search. Only with ``optimize``.
    """

    name: str = "pfs_dynamic"
    optimize: bool = True
    max_sequences: int = 0
    optimize_share: float = 0.1
    certify_found: bool = True


class PfsDynamic(Pfs):
    """PFS with CoM states, learned dynamics and a final whole-sequence optimization (Ch. VI)."""

    Config = PfsDynamicConfig
    extensions = (COM_STATE,)

    def __init__(self, config: PfsDynamicConfig, context: Any, **components: Any) -> None:
        if not 0.0 <= config.optimize_share < 1.0:
            raise InputError(f"planner.optimize_share must be in [0, 1), got {config.optimize_share}")
        super().__init__(config, context, **components)
        self.settings = OptimizerSettings()

    def annotate(self, transitions: list[Transition]) -> None:
        """Each child's :data:`COM_STATE` is the CoM state its edge is predicted to end in (§6.5).

        The next expansion's predictions start from there; the plan's stances
        get the optimized CoM states instead (:func:`with_optimized_com`).
        """
        for t in transitions:
            prediction = t.child.get(EDGE_DYNAMICS)
            if prediction is not None:
                t.child.attach(COM_STATE, CentroidalState(prediction.com, prediction.com_velocity))

    def plan(self, limits: SearchLimits) -> PlanOutcome:
        config: PfsDynamicConfig = self.config  # type: ignore[assignment]
        clock = time.monotonic() if limits.started is None else limits.started
        deadline = clock + limits.time_limit
        share = config.optimize_share if config.optimize else 0.0
        searched = replace(limits, started=clock, time_limit=(1.0 - share) * limits.time_limit)
        first: dict[str, Any] = {}
        certified: list[DynamicsResult] = []
        if config.certify_found and config.optimize:
            searched = replace(searched, on_solution=self._certifier(limits, clock, deadline, first, certified))
        outcome = super().plan(searched)
        if first:
            outcome.stats["first_feasible"] = first
        result = self.search_result
        result_solutions = list(result.solutions) if result is not None else []
        if outcome.status != "success" or not result_solutions:
            if result is not None and result.reason == "time_limit" and share > 0.0:
                outcome.message += f" (the search's share; planner.optimize_share={share:g} is kept for the dynamics)"
            return outcome
        if not config.optimize:                 # unverified: the plan records no CoM state
            outcome.status, outcome.message = "no_plan", "pfs_dynamic.optimize=false: dynamics not verified"
            outcome.steps = with_com_states(outcome.steps, [None] * len(outcome.stances))
            return outcome
        fallback = (first["solution"], certified[0]) if certified else None
        return self.certify(outcome, result_solutions, limits, deadline, fallback)

    def _certifier(self, limits: SearchLimits, clock: float, deadline: float, first: dict[str, Any],
                   certified: list[DynamicsResult]) -> Callable[[Solution], None]:
        """The search's ``on_solution``: one convex solve of each solution found until one is feasible.

        ``first`` gets, for that one, ``solution`` (its index), ``time_s`` (seconds from ``clock`` until
        its feasibility was known), ``search_s`` (when the search found it), ``certify_s`` (the solves of
        the solutions found until then) and ``attempts``; ``certified`` gets its result.
        """
        robot, environment = self.context.robot, self.context.environment
        count, spent = [0], [0.0]
        chained = limits.on_solution

        def certify(solution: Solution) -> None:
            if chained is not None:
                chained(solution)
            count[0] += 1
            if first or time.monotonic() >= deadline:
                return
            stances, actions = _sequence(solution)
            started = time.perf_counter()
            result = sequence_problem(stances, actions, robot, self.settings, environment).certify(deadline)
            spent[0] += time.perf_counter() - started
            if result.feasible:
                certified.append(result)
                first.update(solution=count[0] - 1, time_s=time.monotonic() - clock, search_s=solution.time_s,
                             certify_s=spent[0], attempts=count[0])

        return certify

    def certify(self, outcome: PlanOutcome, solutions: Sequence[Solution], limits: SearchLimits,
                deadline: float, fallback: tuple[int, DynamicsResult] | None = None) -> PlanOutcome:
        """Optimize the whole sequence of each anytime solution, latest first, until one is feasible (§6.7).

        Parameters
        ----------
        outcome
            The search's outcome (status ``success``, the latest solution as its plan).
        solutions
            The anytime solutions, first to last; at most ``max_sequences`` of the latest are tried.
        limits, deadline
            The command's stop event, and the clock time (``time.monotonic``) every solve ends by.
        fallback
            ``(index, result)``: a solution certified feasible during the search (one convex solve,
            ``certify_found``); when the time runs out before any full optimization succeeds, it is the
            plan, with that trajectory (feasible, its objective not optimized).

        Returns
        -------
        PlanOutcome
            The latest dynamically feasible solution as a ``dynamic`` plan (its
            ``dynamics`` block, each stance's optimized CoM state, the anytime
            history cut after it), else ``no_plan`` saying why; every attempt in
            ``stats.dynamics_optimization``.
        """
        config: PfsDynamicConfig = self.config  # type: ignore[assignment]
        attempts: list[dict[str, Any]] = []
        robot, environment = self.context.robot, self.context.environment
        candidates = list(reversed(solutions))
        if config.max_sequences > 0:
            candidates = candidates[:config.max_sequences]
        for index, solution in zip(range(len(solutions) - 1, -1, -1), candidates):
            if time.monotonic() >= deadline or limits.stop.is_set():
                break
            stances, actions = _sequence(solution)
            started = time.perf_counter()
            result = sequence_problem(stances, actions, robot, self.settings, environment).solve(deadline)
            predictions = [s.get(EDGE_DYNAMICS) for s in solution.states[1:]]
            predicted = sum(p.objective for p in predictions) if all(predictions) else None  # type: ignore[union-attr]
            attempts.append({"solution": index, "status": result.status, "time_s": time.perf_counter() - started,
                             "objective": result.objective if result.feasible else None,
                             "predicted_objective": predicted, "transitions": len(actions)})
            if result.feasible:
                message = "" if index == len(solutions) - 1 else (
                    f"solution {index + 1} of {len(solutions)} is the latest whose whole sequence is dynamically "
                    f"feasible")
                return _dynamic_plan(outcome, solutions, index, result, attempts, message)
        outcome.stats["dynamics_optimization"] = attempts
        outcome.stats["dynamics_optimization_time_s"] = sum(a["time_s"] for a in attempts)
        ran_out = limits.stop.is_set() or time.monotonic() >= deadline
        if ran_out and (len(attempts) < len(candidates) or attempts[-1]["status"] == "time_limit"):
            cause = "interrupted" if limits.stop.is_set() else f"time limit of {limits.time_limit:g} s reached"
            if fallback is not None:
                index, result = fallback
                return _dynamic_plan(outcome, solutions, index, result, attempts,
                                     f"{cause} during the whole-sequence dynamics optimization; solution {index + 1} "
                                     f"of {len(solutions)}, certified when found, keeps its certified trajectory "
                                     f"(feasible, objective not optimized)")
            message = (f"{cause} during the whole-sequence dynamics optimization: {len(attempts)} of "
                       f"{len(candidates)} contact sequences optimized, none confirmed dynamically feasible")
        else:
            message = (f"none of the {len(attempts)} contact sequences found is dynamically feasible "
                       f"(whole-sequence optimization)")
        return PlanOutcome("no_plan", message, [self.graph.start.stance], [], outcome.solutions, outcome.stats)


def _dynamic_plan(outcome: PlanOutcome, solutions: Sequence[Solution], index: int, result: DynamicsResult,
                  attempts: list[dict[str, Any]], message: str) -> PlanOutcome:
    """``outcome`` as the ``dynamic`` plan of solution ``index`` with the feasible trajectory ``result``."""
    solution = solutions[index]
    outcome.stances = [s.stance for s in solution.states]
    outcome.steps = with_optimized_com([edge.info for edge in solution.edges], result)
    outcome.balance = "dynamic"
    outcome.extra = {**outcome.extra, "dynamics": dynamics_document(result)}
    outcome.stats["dynamics_optimization"] = attempts
    outcome.stats["dynamics_optimization_time_s"] = sum(a["time_s"] for a in attempts)
    if index != len(solutions) - 1:
        outcome.solutions = outcome.solutions[:index + 1]
    if message:
        outcome.message = f"{outcome.message}; {message}".lstrip("; ")
    return outcome


def _sequence(solution: Solution) -> tuple[list[Stance], list[tuple[str, ActionType]]]:
    """The stances and ``(end effector, action type)`` moves of an anytime solution."""
    return ([s.stance for s in solution.states],
            [(e.info.transition.action.end_effector, e.info.transition.action.type) for e in solution.edges])


def with_com_states(steps: list[PlanStep], com_states: Sequence[CentroidalState | None]) -> list[PlanStep]:
    """The plan's steps on copies of its states whose :data:`COM_STATE` is ``com_states[i]`` (``None``: none)."""
    if not steps:
        return []
    searched = [steps[0].transition.parent] + [step.transition.child for step in steps]
    states = []
    for state, com_state in zip(searched, com_states, strict=True):
        values = {e: v for e, v in state.values.items() if e is not COM_STATE}
        states.append(State(state.stance, state.last_moved, values if com_state is None
                            else {**values, COM_STATE: com_state}))
    return [PlanStep(Transition(states[k], step.transition.action, states[k + 1]), step.cost_terms)
            for k, step in enumerate(steps)]


def with_optimized_com(steps: list[PlanStep], result: DynamicsResult) -> list[PlanStep]:
    """The plan's steps with the optimized CoM states: stance ``i`` gets the CoM and velocity ``l / M``
    of the first time step of the whole-sequence trajectory labelled ``i`` (where its phases start)."""
    assert result.com is not None and result.lmom is not None
    first: dict[int, int] = {}
    for t, label in enumerate(result.labels):
        first.setdefault(int(label), t)
    return with_com_states(steps, [CentroidalState(result.com[first[i]], result.lmom[first[i]] / result.mass)
                                   for i in range(len(steps) + 1)])


__all__ = ["DynamicsChecker", "DynamicsCost", "EDGE_DYNAMICS", "EdgePrediction", "PfsDynamic"]
