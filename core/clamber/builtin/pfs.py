"""Planning from Scratch (Ch. III): contact planning as a graph search.

The pipeline is composed once: a transition model proposes the candidates of
one expansion, the feasibility checkers filter them as a batch (cheapest
first, each rejection counted by reason), the edge cost prices the survivors
and the heuristic scores the new states. The search (ANA* by default) runs on
that graph.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any, Callable, Hashable, Sequence

import numpy as np

from clamber.errors import InputError
from clamber.interfaces import (
    Edge,
    EdgeCost,
    FeasibilityChecker,
    Heuristic,
    PlanOutcome,
    Planner,
    PlanningContext,
    PlanStep,
    SearchAlgorithm,
    SearchLimits,
    SearchResult,
    StrategyConfig,
    TransitionModel,
)
from clamber.model.types import State, Transition


@dataclass
class PfsConfig(StrategyConfig):
    name: str = "pfs"


class ContactGraph:
    """The :class:`~clamber.interfaces.SearchProblem` of PFS, built from the strategies.

    It binds the heuristic to the transition model (:meth:`Heuristic.bind`),
    passes on the heuristic's ``sound_infinity`` to the search, and refuses
    an edge cost term that is negative, NaN or infinite, naming the
    ``edge_cost`` strategy and term.
    """

    name = "pfs"

    def __init__(self, context: PlanningContext, transitions: TransitionModel,
                 checkers: Sequence[FeasibilityChecker], edge_costs: Sequence[EdgeCost],
                 heuristic: Heuristic, annotate: Callable[[list[Transition]], None] | None = None) -> None:
        self.annotate = annotate  # the planner's hook on each expansion's priced transitions (Pfs.annotate)
        self.environment = context.environment
        self.start = State(context.environment.start)
        self.transitions = transitions
        self.checkers = sorted(checkers, key=lambda c: c.cost_rank)
        self.edge_costs = list(edge_costs)
        self.heuristic_model = heuristic
        heuristic.bind(transitions)
        self.sound_infinity = bool(heuristic.sound_infinity)
        self.rejections: Counter[str] = Counter()
        self.candidates = 0

    def key(self, state: State) -> Hashable:
        return state.key()

    def is_goal(self, state: State) -> bool:
        return self.environment.reached_goal(state.stance)

    def feasible(self, candidates: list[Transition]) -> list[Transition]:
        """Run the checkers cheapest first; a candidate stops at its first rejection."""
        alive = candidates
        for checker in self.checkers:
            if not alive:
                break
            verdicts = checker.reject(alive)
            kept = []
            for transition, reason in zip(alive, verdicts):
                if reason is None:
                    kept.append(transition)
                else:
                    self.rejections[reason] += 1
            alive = kept
        return alive

    def expand(self, state: State) -> list[Edge]:
        candidates = self.transitions.candidates(state)
        self.candidates += len(candidates)
        alive = self.feasible(candidates)
        if not alive:
            return []
        terms: dict[str, np.ndarray] = {}
        for cost in self.edge_costs:
            for name, values in cost.terms(alive).items():
                if name in terms:
                    raise InputError(f"edge cost term {name!r} is produced by two edge_cost strategies")
                terms[name] = self._checked_term(cost, name, values, alive)
        if self.annotate is not None:
            self.annotate(alive)
        total = np.sum(np.vstack(list(terms.values())), axis=0) if terms else np.zeros(len(alive))
        names = list(terms)
        rows = zip(*(values.tolist() for values in terms.values())) if terms else ((),) * len(alive)
        return [Edge(transition.child, cost, PlanStep(transition, dict(zip(names, row))))
                for transition, cost, row in zip(alive, total.tolist(), rows)]

    @staticmethod
    def _checked_term(cost: EdgeCost, name: str, values: Any, alive: list[Transition]) -> np.ndarray:
        """One term's values as floats, refused unless finite and ≥ 0 (a search needs Δg ≥ 0)."""
        array = np.asarray(values, dtype=float).reshape(-1)
        if array.shape != (len(alive),):
            raise InputError(f"edge_cost {cost.config.name!r}: term {name!r} gave {array.size} values "
                             f"for {len(alive)} transitions")
        bad = ~(np.isfinite(array) & (array >= 0.0))
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"edge_cost {cost.config.name!r}: term {name!r} is {float(array[i])!r} for the "
                             f"{alive[i].action.type.value} {alive[i].action.end_effector} transition; "
                             "edge costs must be finite and >= 0")
        return array

    def heuristic(self, states: Sequence[State]) -> np.ndarray:
        values = np.asarray(self.heuristic_model.estimate(states), dtype=float).reshape(-1)
        if values.shape != (len(states),) or np.any(np.isnan(values)) or np.any(values < 0.0):
            raise InputError(f"heuristic {self.heuristic_model.config.name!r} must give one value >= 0 "
                             f"(or +inf) per state, got {values.tolist()[:5]}")
        return values


class Pfs(Planner):
    """Plain PFS: one search from the start stance to the goal region (Ch. III).

    ``search_result`` keeps the last search's :class:`~clamber.interfaces.SearchResult`
    (every anytime solution with its states and edges) for planners built on
    PFS, which post-process the solutions, and for benchmarks.
    """

    Config = PfsConfig
    components = ("search", "transition", "feasibility", "edge_cost", "heuristic")

    def __init__(self, config: PfsConfig, context: PlanningContext, *, search: SearchAlgorithm,
                 transition: TransitionModel, feasibility: Sequence[FeasibilityChecker],
                 edge_cost: Sequence[EdgeCost], heuristic: Heuristic) -> None:
        super().__init__(config, context)
        self.search = search
        self.graph = ContactGraph(context, transition, feasibility, edge_cost, heuristic, self.annotate)
        self.search_result: SearchResult | None = None

    def annotate(self, transitions: list[Transition]) -> None:
        """Attach this planner's state extensions (its ``extensions``) to the children of one expansion.

        Called once per expansion on the feasible, priced transitions, before
        the search sees the children; plain PFS attaches nothing.
        """

    def plan(self, limits: SearchLimits) -> PlanOutcome:
        result = self.search_result = self.search.search(self.graph, limits)
        best = result.best
        stats: dict[str, Any] = {
            "planning_time_s": result.elapsed_s, "expansions": result.expansions,
            "generated": result.generated, "candidates": self.graph.candidates,
            "expansions_per_s": result.expansions / max(result.elapsed_s, 1e-9),
            "rejections": dict(sorted(self.graph.rejections.items())), "end_reason": result.reason,
        }
        solutions = [{"time_s": s.time_s, "cost": s.cost} for s in result.solutions]
        if best is None:
            stance = self.graph.start.stance
            if result.reason == "interrupted":
                return PlanOutcome("timeout", "interrupted before any plan was found", [stance], [],
                                   solutions, stats)
            messages = {
                "exhausted": "search exhausted: no contact sequence reaches the goal in this transition model",
                "time_limit": f"time limit of {limits.time_limit:g} s reached before any plan was found",
                "expansion_limit": f"expansion limit of {limits.max_expansions} reached before any plan",
            }
            return PlanOutcome("no_plan", messages.get(result.reason, result.reason), [stance], [],
                               solutions, stats)
        steps = [edge.info for edge in best.edges]
        stances = [state.stance for state in best.states]
        message = {"exhausted": "optimal: search space exhausted",
                   "time_limit": "time limit reached; best plan so far",
                   "interrupted": "interrupted; best plan so far"}.get(result.reason, "")
        return PlanOutcome("success", message, stances, steps, solutions, stats)
