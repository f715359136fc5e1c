"""Shared machinery of the graph searches: nodes, relaxation, limits, paths, progress.

Relaxation (Alg. 1 l.15–18) is where a search trusts its problem, so
:class:`SearchRun` checks what it is given: every edge cost must be finite
and ≥ 0 (a negative cost would let parent pointers form a cycle, a NaN cost
compares false with everything), and when one expansion yields several edges
to the same child key only the cheapest is relaxed.
"""
from __future__ import annotations

import math
import time
from typing import Hashable, Sequence

import numpy as np

from clamber.errors import InputError
from clamber.interfaces.search import (
    Edge,
    SearchAlgorithm,
    SearchLimits,
    SearchProblem,
    SearchResult,
    Solution,
)
from clamber.search.frontier import SearchNode


def problem_name(problem: SearchProblem) -> str:
    """How an error names the problem: its ``name`` attribute, else its class."""
    return str(getattr(problem, "name", None) or type(problem).__name__)


class SearchRun:
    """One run of a search: the node table, counters and the clock.

    ``sound_infinity`` is the problem's ``sound_infinity`` attribute (absent
    means ``False``): whether its heuristic's +inf is a proof that the goal is
    unreachable (see :class:`~clamber.interfaces.Heuristic`). Only then may a
    search prune a state for h = +inf (:meth:`hopeless`); otherwise such a
    state is expanded after every state of finite h.
    """

    def __init__(self, problem: SearchProblem, limits: SearchLimits) -> None:
        self.problem = problem
        self.limits = limits
        self.sound_infinity = bool(getattr(problem, "sound_infinity", False))
        self.nodes: dict[Hashable, SearchNode] = {}
        self.solutions: list[Solution] = []
        self.expansions = 0
        self.generated = 0
        self.started = limits.started if limits.started is not None else time.monotonic()
        self._last_progress = self.started
        start_h = self._heuristic([problem.start])[0]
        self.start_key = problem.key(problem.start)
        self.nodes[self.start_key] = SearchNode(problem.start, 0.0, start_h, None, None)

    @property
    def elapsed(self) -> float:
        return time.monotonic() - self.started

    def hopeless(self, node: SearchNode) -> bool:
        """Whether ``node`` may be pruned as unreachable: h = +inf from a sound-infinity heuristic."""
        return self.sound_infinity and node.h == math.inf

    def stop_reason(self) -> str | None:
        """Why the search must stop now (time limit, interrupt, expansion cap), or None."""
        if self.limits.stop.is_set():
            return "interrupted"
        if self.elapsed >= self.limits.time_limit:
            return "time_limit"
        if self.limits.max_expansions is not None and self.expansions >= self.limits.max_expansions:
            return "expansion_limit"
        return None

    def _heuristic(self, states: Sequence[object]) -> np.ndarray:
        values = np.asarray(self.problem.heuristic(states), dtype=float).reshape(-1)
        if values.shape != (len(states),) or np.any(np.isnan(values)) or np.any(values < 0.0):
            raise InputError(f"search problem {problem_name(self.problem)}: the heuristic must give one "
                             f"value >= 0 (or +inf) per state, got {values.tolist()[:5]}")
        return values

    def _checked_costs(self, edges: Sequence[Edge]) -> list[float]:
        """The edges' costs as floats, refused unless every one is finite and ≥ 0."""
        costs = [float(edge.cost) for edge in edges]
        if not all(0.0 <= cost < math.inf for cost in costs):  # NaN fails both comparisons
            bad = next(cost for cost in costs if not 0.0 <= cost < math.inf)
            raise InputError(f"search problem {problem_name(self.problem)}: edge cost {bad!r}; "
                             "edge costs must be finite and >= 0")
        return costs

    def successors(self, key: Hashable) -> list[tuple[Hashable, SearchNode]]:
        """Expand ``key``; relax each successor; return those whose g improved (Alg. 1 l.15–18).

        Of several edges to one child key the cheapest wins (the first of equal
        ones); every new state gets its own heuristic value, from one batched call.
        """
        node = self.nodes[key]
        self.expansions += 1
        edges = self.problem.expand(node.state)
        self.generated += len(edges)
        g, key_of, nodes = node.g, self.problem.key, self.nodes
        cheapest: dict[Hashable, tuple[float, Edge, float]] = {}
        for edge, cost in zip(edges, self._checked_costs(edges)):
            g_new = g + cost
            child_key = key_of(edge.child)
            kept = cheapest.get(child_key)
            if kept is None or g_new < kept[0]:
                cheapest[child_key] = (g_new, edge, cost)
        improved = [(child_key, g_new, edge, cost) for child_key, (g_new, edge, cost) in cheapest.items()
                    if child_key not in nodes or g_new < nodes[child_key].g]
        fresh = [edge.child for child_key, _, edge, _ in improved if child_key not in nodes]
        fresh_h = iter(self._heuristic(fresh).tolist()) if fresh else iter(())
        result = []
        for child_key, g_new, edge, cost in improved:
            known = nodes.get(child_key)
            if known is None:
                known = nodes[child_key] = SearchNode(edge.child, g_new, next(fresh_h), key, edge, cost)
            else:
                known.g, known.parent, known.edge, known.state = g_new, key, edge, edge.child
                known.edge_cost = cost
            result.append((child_key, known))
        self._progress()
        return result

    def record_solution(self, key: Hashable) -> Solution:
        """Reconstruct the path to ``key`` and report it (anytime history).

        The walk up the parent pointers visits each node at most once: with
        costs ≥ 0 they form a tree, and a cycle (a bug) raises instead of looping.
        The solution's cost is that of the path walked (the sum of its edge
        costs), which is below the goal's ``g`` when an ancestor was reached
        more cheaply after the goal's ``g`` was set.
        """
        states, edges = [], []
        cost = 0.0
        seen: set[Hashable] = set()
        cursor: Hashable | None = key
        while cursor is not None:
            if cursor in seen:
                raise RuntimeError(f"parent cycle through {cursor!r} in the search tree")
            seen.add(cursor)
            node = self.nodes[cursor]
            states.append(node.state)
            if node.edge is not None:
                edges.append(node.edge)
                cost += node.edge_cost
            cursor = node.parent
        solution = Solution(tuple(reversed(states)), tuple(reversed(edges)), cost, self.elapsed)
        self.solutions.append(solution)
        if self.limits.on_solution is not None:
            self.limits.on_solution(solution)
        return solution

    def _progress(self, force: bool = False) -> None:
        callback = self.limits.on_progress
        if callback is None:
            return
        now = time.monotonic()
        if force or now - self._last_progress >= self.limits.progress_every:
            self._last_progress = now
            best = self.solutions[-1].cost if self.solutions else math.inf
            callback({"elapsed_s": now - self.started, "expansions": self.expansions,
                      "generated": self.generated, "open": None, "best_cost": best,
                      "solutions": len(self.solutions)})

    def result(self, reason: str) -> SearchResult:
        return SearchResult(self.solutions, reason, self.expansions, self.generated, self.elapsed)


class GraphSearch(SearchAlgorithm):
    """Base of the searches in this package (they share :class:`SearchRun`)."""

    def search(self, problem: SearchProblem, limits: SearchLimits) -> SearchResult:
        return self.run(SearchRun(problem, limits))

    def run(self, run: SearchRun) -> SearchResult:  # pragma: no cover - abstract
        raise NotImplementedError
