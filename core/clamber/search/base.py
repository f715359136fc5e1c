"""Shared machinery of the graph searches: nodes, relaxation, limits, paths, progress."""
from __future__ import annotations

import math
import time
from typing import Any, Hashable

from clamber.interfaces.search import (
    SearchAlgorithm,
    SearchLimits,
    SearchProblem,
    SearchResult,
    Solution,
)
from clamber.search.frontier import SearchNode


class SearchRun:
    """One run of a search: the node table, counters and the clock."""

    def __init__(self, problem: SearchProblem, limits: SearchLimits) -> None:
        self.problem = problem
        self.limits = limits
        self.nodes: dict[Hashable, SearchNode] = {}
        self.solutions: list[Solution] = []
        self.expansions = 0
        self.generated = 0
        self.started = limits.started if limits.started is not None else time.monotonic()
        self._last_progress = self.started
        start_h = float(problem.heuristic([problem.start])[0])
        self.start_key = problem.key(problem.start)
        self.nodes[self.start_key] = SearchNode(problem.start, 0.0, start_h, None, None)

    @property
    def elapsed(self) -> float:
        return time.monotonic() - self.started

    def stop_reason(self) -> str | None:
        """Why the search must stop now (time limit, interrupt, expansion cap), or None."""
        if self.limits.stop.is_set():
            return "interrupted"
        if self.elapsed >= self.limits.time_limit:
            return "time_limit"
        if self.limits.max_expansions is not None and self.expansions >= self.limits.max_expansions:
            return "expansion_limit"
        return None

    def successors(self, key: Hashable) -> list[tuple[Hashable, SearchNode]]:
        """Expand ``key``; relax each successor; return those whose g improved (Alg. 1 l.15–18)."""
        node = self.nodes[key]
        self.expansions += 1
        edges = self.problem.expand(node.state)
        self.generated += len(edges)
        if not edges:
            self._progress()
            return []
        child_keys = [self.problem.key(e.child) for e in edges]
        improved: list[tuple[Hashable, Any]] = []
        fresh_states = []
        for child_key, edge in zip(child_keys, edges):
            g_new = node.g + edge.cost
            known = self.nodes.get(child_key)
            if known is not None and g_new >= known.g:
                continue
            improved.append((child_key, edge))
            if known is None:
                fresh_states.append(edge.child)
        fresh_h = iter(self.problem.heuristic(fresh_states)) if fresh_states else iter(())
        result = []
        for child_key, edge in improved:
            known = self.nodes.get(child_key)
            g_new = node.g + edge.cost
            if known is None:
                known = SearchNode(edge.child, g_new, float(next(fresh_h)), key, edge)
                self.nodes[child_key] = known
            else:
                known.g, known.parent, known.edge, known.state = g_new, key, edge, edge.child
            result.append((child_key, known))
        self._progress()
        return result

    def record_solution(self, key: Hashable) -> Solution:
        """Reconstruct the path to ``key`` and report it (anytime history)."""
        states, edges = [], []
        cursor: Hashable | None = key
        while cursor is not None:
            node = self.nodes[cursor]
            states.append(node.state)
            if node.edge is not None:
                edges.append(node.edge)
            cursor = node.parent
        solution = Solution(tuple(reversed(states)), tuple(reversed(edges)), self.nodes[key].g, self.elapsed)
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
