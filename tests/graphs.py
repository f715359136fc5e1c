"""Small explicit graphs for the search tests (a SearchProblem without robots)."""
from __future__ import annotations

import heapq
import math
from typing import Hashable, Sequence

import numpy as np

from clamber.interfaces import Edge


class GridGraph:
    """A 4-connected weighted grid; start (0, 0), goal (n-1, n-1); h = Manhattan × min weight."""

    def __init__(self, n: int, seed: int, blocked: float = 0.2) -> None:
        rng = np.random.default_rng(seed)
        self.n = n
        self.weight = rng.uniform(1.0, 5.0, size=(n, n))
        self.blocked = rng.random((n, n)) < blocked
        self.blocked[0, 0] = self.blocked[n - 1, n - 1] = False
        self.start = (0, 0)
        self.goal = (n - 1, n - 1)
        self.expanded: list[Hashable] = []

    def key(self, state):  # type: ignore[no-untyped-def]
        return state

    def is_goal(self, state) -> bool:  # type: ignore[no-untyped-def]
        return state == self.goal

    def expand(self, state) -> list[Edge]:  # type: ignore[no-untyped-def]
        self.expanded.append(state)
        i, j = state
        out = []
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            a, b = i + di, j + dj
            if 0 <= a < self.n and 0 <= b < self.n and not self.blocked[a, b]:
                out.append(Edge((a, b), float(self.weight[a, b])))
        return out

    def heuristic(self, states: Sequence) -> np.ndarray:  # type: ignore[type-arg]
        return np.array([abs(self.n - 1 - i) + abs(self.n - 1 - j) for i, j in states], dtype=float)

    def optimal_cost(self) -> float:
        """Dijkstra, for reference."""
        best = {self.start: 0.0}
        queue = [(0.0, self.start)]
        while queue:
            g, s = heapq.heappop(queue)
            if s == self.goal:
                return g
            if g > best[s]:
                continue
            for e in self.expand(s):
                if g + e.cost < best.get(e.child, math.inf):
                    best[e.child] = g + e.cost
                    heapq.heappush(queue, (g + e.cost, e.child))
        return math.inf
