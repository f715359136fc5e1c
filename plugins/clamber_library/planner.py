"""Retrieve and Adapt (RA, Ch. IV §4.5, Alg. 3): plan by reusing the library's plans.

``planner=ra``: the plan library's candidates for the environment come in the
order of Alg. 3 (clusters by their representative's Ξ, then members by their
own Ξ, Eq. 4.8); each is adapted — its contacts moved into the environment's
contact regions (§4.5.2, :func:`clamber_library.adaptation.adapt`), and when
that plan fails a check, placed as the transition model places steps
(:func:`clamber_library.projection.project_sequence`); the start stance is the
environment's and the last must reach the goal — then every transition of the
adapted plan goes through the planner's feasibility checkers — the same
pipeline PFS uses (quasi-static balance, footprint, reach, collision; the
kinematics checker where configured) — and, when a motion generator is
configured, the whole sequence through it (the seed's CES: an optimisation
failure rejects the candidate; the motion found is reported in ``stats.motion``
— the motion generator interface has no plan-file form of its trajectory, which
``clamber motion PLAN method=ces`` writes). The candidates are tried with the clusters
visited in turn, ``planner.cluster_patience`` members at a time
(:func:`~clamber_library.trial_order.interleaved_order`: a permutation of Alg. 3's order, which keeps each
cluster's members in their order); an adapted plan that places contacts near dead ends of the
earlier repairs (a step with no feasible way,
:meth:`~clamber_library.repair.StepCache.near_dead_end`) is checked after all the others. The first
candidate that passes wins. When a pass over every candidate finds none and time is left, RA deepens
(anytime): up to ``planner.deepening`` further passes, each over the adaptations whose repair failed
(``unrepaired``; an ``unplaced`` one cannot change) with a larger repair effort
(:meth:`~clamber_library.repair.Effort.deeper`: a wider radius, more alternatives per step, more steps
tried, farther foot nudges). When none passes after the deepest pass (every adaptation of every
candidate checked, the repairable ones at the deepest effort) the status is ``library_exhausted``, and
``timeout`` when the time limit or an interrupt comes first. The candidates' repairs share one
:class:`~clamber_library.repair.StepCache` per environment (``stats.repair_cache_hits``).
"""
from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from clamber.errors import InputError
from clamber.interfaces import (
    EdgeCost,
    FeasibilityChecker,
    TransitionModel,
    PlanOutcome,
    Planner,
    PlanningContext,
    PlanStep,
    TIME_LIMIT,
    SearchLimits,
    StrategyConfig,
)
from clamber.interfaces.options import option
from clamber.interfaces.plan_library import PlanLibrary, RetrievedPlan
from clamber.model.types import Action, Stance, Transition

from clamber_library.repair import Effort, StepCache
from clamber_library.trial_order import interleaved_order

#: the adaptations of a candidate (:attr:`RaConfig.adaptations`)
ADAPTATIONS = ("regions", "projection")
#: the status of a plan document when every candidate of the library failed (Alg. 3's "library exhausted")
LIBRARY_EXHAUSTED = "library_exhausted"


@dataclass
class RaConfig(StrategyConfig):
    """Options of ``planner=ra``.

    Attributes
    ----------
    motion
        Registry name of the motion generator every adapted plan must pass (``ces``: the seed's
        contact-consistent elastic strips, in the kinematics plugin); ``""`` for none. When the
        named generator is not installed, RA runs without it and says so in ``stats.motion``.
    adaptations
        How a candidate's contacts are placed, tried in this order until one passes the checks:
        ``regions`` (§4.5.2: each contact into its nearest contact region,
        :func:`clamber_library.adaptation.adapt`) and ``projection`` (each contact placed as the
        transition model places a step, :func:`clamber_library.projection.project_sequence`).
    repair_radius
        A step of the adapted plan that fails a check is replaced by the nearest feasible step of the
        transition model within this contact distance (Eq. 4.2, m; :mod:`clamber_library.repair`);
        0: no replacement, every adapted step must pass as it is.
    cluster_patience
        Candidates of one cluster tried before the next cluster's turn: the clusters of Alg. 3's
        order are visited round robin, this many members at a time
        (:func:`clamber_library.trial_order.interleaved_order`; every candidate is still tried before
        the library is exhausted); 0: Alg. 3's order, each cluster to its last member.
    dead_end_distance
        An adapted plan that places contacts within this distance (m) of dead ends of the
        environment's earlier repairs (a step's contact with no feasible way to it,
        :class:`~clamber_library.repair.StepCache`) is checked after every other candidate — still
        checked, so ``library_exhausted`` means every adaptation of every candidate failed; 0: none
        deferred.
    dead_end_count
        How many dead ends (counted with repetition, over all the contacts the plan places) must lie
        within ``dead_end_distance`` for the plan to be deferred.
    deepening
        Further passes (anytime deepening) when a pass over every candidate found no plan and time is
        left: pass k (1, 2, …) repairs again, in the order they were tried, the adaptations the
        previous pass left ``unrepaired``, with the effort of
        :meth:`clamber_library.repair.Effort.deeper` — radius ``repair_radius + k ·
        deepening_radius``, k + 1 times the foot nudges' reach, and max(1, k) times the
        alternatives a step and the steps tried per plan step; 0: one pass.
    deepening_radius
        Repair radius (m) added per deepening pass.
    """

    name: str = "ra"
    motion: str = "ces"
    adaptations: list[str] = field(default_factory=lambda: list(ADAPTATIONS))
    repair_radius: float = option(0.15, ge=0)
    cluster_patience: int = option(2, ge=0)
    dead_end_distance: float = option(0.12, ge=0)
    dead_end_count: int = option(2, ge=1)
    deepening: int = option(3, ge=0)
    deepening_radius: float = option(0.05, ge=0)

    def __post_init__(self) -> None:
        unknown = [a for a in self.adaptations if a not in ADAPTATIONS]
        if unknown or not self.adaptations:
            raise InputError(f"planner.adaptations must be a non-empty list of {list(ADAPTATIONS)}, "
                             f"got {self.adaptations}")


class PlanPipeline:
    """What checks and prices a candidate plan: the PFS pipeline's transition model, checkers and edge costs.

    Parameters
    ----------
    transition, checkers, edge_costs
        The planner's ``transition``, ``feasibility`` and ``edge_cost`` components (those of PFS).
    motion
        The motion generator, or ``None``.
    """

    def __init__(self, transition: TransitionModel, checkers: Sequence[FeasibilityChecker],
                 edge_costs: Sequence[EdgeCost], motion: Any | None) -> None:
        self.transition = transition
        self.checkers = sorted(checkers, key=lambda c: c.cost_rank)
        self.edge_costs = list(edge_costs)
        self.motion = motion

    def steps(self, transitions: list[Transition]) -> list[PlanStep]:
        """Every transition priced by the edge costs (their named terms), as a plan's steps."""
        terms: dict[str, np.ndarray] = {}
        for cost in self.edge_costs:
            for name, values in cost.terms(transitions).items():
                if name in terms:
                    raise InputError(f"edge cost term {name!r} is produced by two edge_cost strategies")
                terms[name] = np.asarray(values, dtype=float).reshape(-1)
        return [PlanStep(t, {name: float(values[i]) for name, values in terms.items()})
                for i, t in enumerate(transitions)]


class RetrieveAndAdapt(Planner):
    """``planner=ra``: Alg. 3 — retrieve candidates, adapt each, first feasible wins."""

    Config = RaConfig
    components = ("plan_library", "transition", "feasibility", "edge_cost")
    component_defaults = {"plan_library": "sqlite"}

    def __init__(self, config: RaConfig, context: PlanningContext, *, plan_library: PlanLibrary,
                 transition: TransitionModel, feasibility: Sequence[FeasibilityChecker],
                 edge_cost: Sequence[EdgeCost]) -> None:
        super().__init__(config, context)
        self.library = plan_library
        self.motion_note: dict[str, Any] = {"generator": config.motion or None}
        self.pipeline = PlanPipeline(transition, feasibility, edge_cost, self._motion_generator(config.motion))
        self.rejections: Counter[str] = Counter()   # the checkers' reasons over every step tried
        self.adaptation: dict[str, Any] | None = None   # how the plan found was adapted

    def _motion_generator(self, name: str) -> Any | None:
        """The motion generator ``name`` through the registry (never by import), or ``None``."""
        if not name:
            return None
        registry = self.context.strategies
        if name not in registry.strategies.get("motion_generator", {}):
            self.motion_note["unavailable"] = (f"motion generator {name!r} is not installed "
                                               "(the kinematics plugin provides ces); plans are not moved")
            return None
        return registry.build("motion_generator", {"name": name}, self.context)

    def plan(self, limits: SearchLimits) -> PlanOutcome:
        started = limits.started if limits.started is not None else time.monotonic()
        deadline = started + limits.time_limit     # the motion generator stops there too
        environment = self.context.environment
        from clamber_library.regions import contact_regions

        regions = contact_regions(environment, self.context.robot)
        candidates = self.library.candidates(environment)
        retrieval_s = time.monotonic() - started
        failures: Counter[str] = Counter()
        cache = StepCache()   # the repairs of this environment share expansions and verdicts
        stats: dict[str, Any] = {"library_size": len(self.library), "candidates": len(candidates),
                                 "retrieval_time_s": retrieval_s, "tried": 0, "failures": failures,
                                 "motion": None}

        def outcome(status: str, message: str, stances: list[Stance], steps: list[PlanStep],
                    solutions: list[dict[str, float]]) -> PlanOutcome:
            stats["planning_time_s"] = time.monotonic() - started
            passes[0]["tried"] = stats["tried"]   # the first pass tries candidates, the deeper ones adaptations
            passes[-1]["unrepaired"] = len(unrepaired)   # those the last pass left, up to its end
            stats["failures"] = dict(sorted((reason, n) for reason, n in failures.items() if n))
            stats["rejections"] = dict(sorted(self.rejections.items()))
            stats["optimisation_failures"] = sum(n for reason, n in failures.items() if reason.endswith(":motion"))
            stats["repair_cache_hits"] = cache.hits
            stats["motion"] = dict(self.motion_note)
            return PlanOutcome(status, message, stances, steps, solutions, stats)

        start = environment.start
        cluster_ids = getattr(candidates, "cluster_ids", None)   # a lazy sequence gives them unbuilt
        order = interleaved_order(cluster_ids if cluster_ids is not None else [c.cluster for c in candidates],
                                  self.config.cluster_patience)  # type: ignore[attr-defined]
        deferred: list[tuple[int, RetrievedPlan, str, tuple[list[Stance], list[Action]]]] = []
        unrepaired: list[tuple[int, RetrievedPlan, str, tuple[list[Stance], list[Action]]]] = []
        effort = Effort(self.config.repair_radius)  # type: ignore[attr-defined]
        passes: list[dict[str, Any]] = [{"level": 0, **effort.summary(), "tried": 0, "unrepaired": 0}]
        stats.update(deferred=0, deferred_tried=0, passes=passes)

        def stopped() -> str | None:
            if limits.stop.is_set():
                return "interrupted"
            if time.monotonic() - started >= limits.time_limit:
                return f"time limit of {limits.time_limit:g} s reached"
            return None

        def repair_stop() -> bool:   # asked by the repairs before each step
            return stopped() is not None

        def success(rank: int, retrieved: RetrievedPlan, found: tuple[list[Stance], list[PlanStep]]) -> PlanOutcome:
            stances, steps = found
            cost = float(sum(sum(step.cost_terms.values()) for step in steps))
            stats.update(plan_id=retrieved.plan_id, cluster=retrieved.cluster, score=retrieved.score,
                         alg3_rank=rank, transform=list(retrieved.transform), adaptation=self.adaptation)
            return outcome("success", f"library plan {retrieved.plan_id} adapted (candidate {stats['tried']} "
                           f"of {len(candidates)}, Ξ = {retrieved.score:.3f})", stances, steps,
                           [{"time_s": time.monotonic() - started, "cost": cost}])

        for rank in order:
            if (reason := stopped()) is not None:
                return outcome("timeout", f"{reason} after {stats['tried']} of {len(candidates)} library "
                               "candidates, none feasible", [start], [], [])
            retrieved = candidates[rank]
            stats["tried"] += 1
            before = len(deferred)
            found = self._try(retrieved, regions, failures, cache, deadline, repair_stop, effort,
                              lambda method, adapted: deferred.append((rank, retrieved, method, adapted)),
                              lambda method, adapted: unrepaired.append((rank, retrieved, method, adapted)))
            stats["deferred"] += len(deferred) - before
            if found is not None:
                return success(rank, retrieved, found)
        for rank, retrieved, method, adapted in deferred:   # near a dead end: tried last, but tried
            if (reason := stopped()) is not None:
                return outcome("timeout", f"{reason} after {stats['tried']} of {len(candidates)} library "
                               f"candidates and {stats['deferred_tried']} of the {stats['deferred']} adaptations "
                               "deferred near dead ends, none feasible", [start], [], [])
            stats["deferred_tried"] += 1
            found = self._check(method, adapted, failures, cache, deadline, repair_stop, effort,
                                lambda method, adapted: unrepaired.append((rank, retrieved, method, adapted)))
            if found is not None:
                self.adaptation["deferred"] = True  # type: ignore[index]
                return success(rank, retrieved, found)
        passes[0]["unrepaired"] = len(unrepaired)
        for level in range(1, self.config.deepening + 1):  # type: ignore[attr-defined]
            if not unrepaired:   # nothing a larger effort could change
                break
            effort = Effort(self.config.repair_radius).deeper(level,  # type: ignore[attr-defined]
                                                              self.config.deepening_radius)  # type: ignore[attr-defined]
            todo, unrepaired = unrepaired, []
            passes.append({"level": level, **effort.summary(), "tried": 0, "unrepaired": 0})
            for rank, retrieved, method, adapted in todo:
                if (reason := stopped()) is not None:
                    return outcome("timeout", f"{reason} in deepening pass {level} after {passes[-1]['tried']} "
                                   f"of the {len(todo)} adaptations left unrepaired, none feasible",
                                   [start], [], [])
                passes[-1]["tried"] += 1
                failures[f"{method}:unrepaired"] -= 1   # its verdict is now this pass's
                found = self._check(method, adapted, failures, cache, deadline, repair_stop, effort,
                                    lambda method, adapted: unrepaired.append((rank, retrieved, method, adapted)))
                if found is not None:
                    self.adaptation["effort_level"] = level  # type: ignore[index]
                    return success(rank, retrieved, found)
            passes[-1]["unrepaired"] = len(unrepaired)
        if any(n and reason.endswith((":motion_stopped", ":repair_stopped"))   # stopped, not refuted: no verdict
               for reason, n in failures.items()):
            return outcome("timeout", f"time limit of {limits.time_limit:g} s reached in a repair or the motion "
                           f"generation after {stats['tried']} of {len(candidates)} library candidates, none "
                           "feasible", [start], [], [])
        return outcome(LIBRARY_EXHAUSTED, f"library exhausted: none of {len(candidates)} candidates of "
                       f"{len(self.library)} plans is feasible here ({len(passes)} repair passes)", [start], [], [])

    def _try(self, retrieved: RetrievedPlan, regions: Any, failures: Counter[str], cache: StepCache,
             deadline: float, stop: Callable[[], bool], effort: Effort,
             defer: Callable[[str, tuple[list[Stance], list[Action]]], None],
             unrepaired: Callable[[str, tuple[list[Stance], list[Action]]], None]
             ) -> tuple[list[Stance], list[PlanStep]] | None:
        """Adapt one candidate (each adaptation of ``config.adaptations`` in turn), repair and check it.

        The plan of the first adaptation that passes, or ``None`` with each failure counted as
        ``<adaptation>:<reason>``: ``unplaced`` (a contact without a place, or the goal not reached),
        ``unrepaired`` (a step with no feasible replacement, :func:`clamber_library.repair.repair`),
        ``motion`` (an optimisation failure of the motion generator); ``repair_stopped`` and
        ``motion_stopped`` are no verdict (``stop`` — the deadline or an interrupt — came within the
        repair, or the motion generator reached ``deadline``). An adapted plan that places
        contacts within ``config.dead_end_distance`` of ``config.dead_end_count`` dead ends of the
        environment's earlier repairs (:meth:`StepCache.near_dead_end`) is handed to ``defer``
        instead, to be checked after every candidate (:meth:`_check`). An adapted plan whose repair
        at ``effort`` fails is handed to ``unrepaired`` (for a deeper pass).
        """
        from clamber_library.adaptation import adapt
        from clamber_library.projection import project_sequence
        from clamber_library.sequence import world_sequence

        environment = self.context.environment
        sequence = world_sequence(retrieved.plan.stances)
        for method in self.config.adaptations:  # type: ignore[attr-defined]
            adapted = adapt(sequence, regions, environment) if method == "regions" else \
                project_sequence(sequence, environment, self.context.robot)
            if adapted is None:
                failures[f"{method}:unplaced"] += 1
                continue
            if cache.near_dead_end(*adapted, self.config.dead_end_distance,  # type: ignore[attr-defined]
                                   self.config.dead_end_count):  # type: ignore[attr-defined]
                defer(method, adapted)
                continue
            found = self._check(method, adapted, failures, cache, deadline, stop, effort, unrepaired)
            if found is not None:
                return found
        return None

    def _check(self, method: str, adapted: tuple[list[Stance], list[Action]], failures: Counter[str],
               cache: StepCache, deadline: float, stop: Callable[[], bool], effort: Effort,
               unrepaired: Callable[[str, tuple[list[Stance], list[Action]]], None]
               ) -> tuple[list[Stance], list[PlanStep]] | None:
        """Repair an adapted plan with ``effort`` and pass it through the motion generator; its stances
        and steps, or ``None`` with the failure counted (see :meth:`_try`; a failed repair is also
        handed to ``unrepaired``)."""
        from clamber_library.repair import RepairStopped, repair

        environment = self.context.environment
        try:
            repaired = repair(adapted[0], adapted[1], environment, self.context.robot, self.pipeline.transition,
                              self.pipeline.checkers, effort, self.rejections, cache=cache, stop=stop)
        except RepairStopped:   # the deadline or an interrupt within the repair: no verdict on this plan
            failures[f"{method}:repair_stopped"] += 1
            return None
        if repaired is None:
            failures[f"{method}:unrepaired"] += 1
            unrepaired(method, adapted)
            return None
        transitions, replaced = repaired
        stances = [environment.start, *(t.child.stance for t in transitions)]
        if self.pipeline.motion is not None:
            trajectory = self.pipeline.motion.generate(stances, [t.action for t in transitions],
                                                       deadline=deadline)
            if trajectory.status != "ok":   # a stop at the deadline is no verdict: the caller reports the time
                failures[f"{method}:motion" if trajectory.reason != TIME_LIMIT else f"{method}:motion_stopped"] += 1
                return None
            self.motion_note.update(status="ok", frames=len(trajectory.q))
        self.adaptation = {"method": method, "steps_replaced": replaced, "deferred": False, "effort_level": 0}
        return stances, self.pipeline.steps(transitions)


__all__ = ["ADAPTATIONS", "LIBRARY_EXHAUSTED", "PlanPipeline", "RaConfig", "RetrieveAndAdapt"]
