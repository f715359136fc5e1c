"""Retrieve and Adapt (RA, Ch. IV §4.5, Alg. 3): plan by reusing the library's plans.

``planner=ra``: the plan library's candidates for the environment come in the
order of Alg. 3 (clusters by their representative's Ξ, then members by their
own Ξ, Eq. 4.8); each is adapted into the environment's contact regions
(:func:`clamber_library.adaptation.adapt`: the start stance is the environment's, the last reaches the goal), then every transition of the
adapted plan goes through the planner's feasibility checkers — the same
pipeline PFS uses (quasi-static balance, footprint, reach, collision; the
kinematics checker where configured) — and, when a motion generator is
configured, the whole sequence through it (the seed's CES: an optimisation
failure rejects the candidate). The first candidate that passes wins; when
none does the status is ``library_exhausted``, and ``timeout`` when the time
limit or an interrupt comes first.
"""
from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from clamber.errors import InputError
from clamber.interfaces import (
    EdgeCost,
    FeasibilityChecker,
    PlanOutcome,
    Planner,
    PlanningContext,
    PlanStep,
    SearchLimits,
    StrategyConfig,
)
from clamber.interfaces.plan_library import PlanLibrary, RetrievedPlan
from clamber.model.types import Action, Stance, State, Transition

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
    """

    name: str = "ra"
    motion: str = "ces"


def plan_transitions(stances: Sequence[Stance], actions: Sequence[Action]) -> list[Transition]:
    """The transitions ``stances[k] → stances[k + 1]`` of a contact sequence, as the search would make them."""
    states = [State(stances[0])] + [State(s, a.end_effector) for s, a in zip(stances[1:], actions)]
    return [Transition(parent, action, child) for parent, action, child in zip(states, actions, states[1:])]


class PlanPipeline:
    """The checks of one candidate plan: the feasibility checkers (cheapest first), edge costs, motion.

    Parameters
    ----------
    checkers, edge_costs
        The planner's ``feasibility`` and ``edge_cost`` components (those of PFS).
    motion
        The motion generator, or ``None``.
    """

    def __init__(self, checkers: Sequence[FeasibilityChecker], edge_costs: Sequence[EdgeCost],
                 motion: Any | None) -> None:
        self.checkers = sorted(checkers, key=lambda c: c.cost_rank)
        self.edge_costs = list(edge_costs)
        self.motion = motion

    def rejection(self, transitions: list[Transition]) -> str | None:
        """The first rejection reason of any transition (checker by checker over the whole plan), or ``None``."""
        for checker in self.checkers:
            for reason in checker.reject(transitions):
                if reason is not None:
                    return str(reason)
        return None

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
    components = ("plan_library", "feasibility", "edge_cost")
    component_defaults = {"plan_library": "sqlite"}

    def __init__(self, config: RaConfig, context: PlanningContext, *, plan_library: PlanLibrary,
                 feasibility: Sequence[FeasibilityChecker], edge_cost: Sequence[EdgeCost]) -> None:
        super().__init__(config, context)
        self.library = plan_library
        self.motion_note: dict[str, Any] = {"generator": config.motion or None}
        self.pipeline = PlanPipeline(feasibility, edge_cost, self._motion_generator(config.motion))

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
        environment = self.context.environment
        from clamber_library.regions import contact_regions

        regions = contact_regions(environment, self.context.robot)
        candidates = self.library.candidates(environment)
        retrieval_s = time.monotonic() - started
        failures: Counter[str] = Counter()
        stats: dict[str, Any] = {"library_size": len(self.library), "candidates": len(candidates),
                                 "retrieval_time_s": retrieval_s, "tried": 0, "failures": failures,
                                 "motion": dict(self.motion_note)}

        def outcome(status: str, message: str, stances: list[Stance], steps: list[PlanStep],
                    solutions: list[dict[str, float]], extra: dict[str, Any] | None = None) -> PlanOutcome:
            stats["planning_time_s"] = time.monotonic() - started
            stats["failures"] = dict(sorted(failures.items()))
            stats["optimisation_failures"] = failures.get("motion", 0)
            return PlanOutcome(status, message, stances, steps, solutions, stats, extra=extra or {})

        start = environment.start
        for retrieved in candidates:
            if limits.stop.is_set() or time.monotonic() - started >= limits.time_limit:
                reason = "interrupted" if limits.stop.is_set() else f"time limit of {limits.time_limit:g} s reached"
                return outcome("timeout", f"{reason} after {stats['tried']} of {len(candidates)} library "
                               "candidates, none feasible", [start], [], [])
            stats["tried"] += 1
            found = self._try(retrieved, regions, failures)
            if found is not None:
                stances, steps, extra = found
                cost = float(sum(sum(step.cost_terms.values()) for step in steps))
                stats.update(plan_id=retrieved.plan_id, cluster=retrieved.cluster, score=retrieved.score,
                             transform=list(retrieved.transform))
                return outcome("success", f"library plan {retrieved.plan_id} adapted (candidate {stats['tried']} "
                               f"of {len(candidates)}, Ξ = {retrieved.score:.3f})", stances, steps,
                               [{"time_s": time.monotonic() - started, "cost": cost}], extra)
        return outcome(LIBRARY_EXHAUSTED, f"library exhausted: none of {len(candidates)} candidates of "
                       f"{len(self.library)} plans is feasible here", [start], [], [])

    def _try(self, retrieved: RetrievedPlan, regions: Any,
             failures: Counter[str]) -> tuple[list[Stance], list[PlanStep], dict[str, Any]] | None:
        """Adapt one candidate and check it; the plan, or ``None`` with its failure counted."""
        from clamber_library.adaptation import adapt
        from clamber_library.sequence import world_sequence

        adapted = adapt(world_sequence(retrieved.plan.stances), regions, self.context.environment)
        if adapted is None:   # a contact out of every region's range, or the goal not reached
            failures["adaptation"] += 1
            return None
        stances, actions = list(adapted[0]), list(adapted[1])
        transitions = plan_transitions(stances, actions)
        reason = self.pipeline.rejection(transitions)
        if reason is not None:
            failures[reason] += 1
            return None
        extra: dict[str, Any] = {}
        if self.pipeline.motion is not None:
            trajectory = self.pipeline.motion.generate(stances, actions)
            if trajectory.status != "ok":
                failures["motion"] += 1
                return None
            extra = trajectory_document(self.pipeline.motion, trajectory)
        return stances, self.pipeline.steps(transitions), extra


def trajectory_document(generator: Any, trajectory: Any) -> dict[str, Any]:
    """The SPEC §2 ``trajectory`` block of a generated motion (when the generator names its joints)."""
    names = getattr(generator, "joint_names", None)
    dt = getattr(generator.config, "dt", None)
    if not names or dt is None:
        return {}
    return {"trajectory": {"dt": float(dt), "joint_names": list(names),
                           "q": [np.asarray(q, dtype=float).tolist() for q in trajectory.q]}}


__all__ = ["LIBRARY_EXHAUSTED", "PlanPipeline", "RaConfig", "RetrieveAndAdapt", "plan_transitions"]
