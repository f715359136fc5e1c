"""The OPEN list shared by the searches: a keyed heap with O(1) random picks.

Stale heap entries are skipped lazily; ``random_pick`` supports the ε-greedy
expansion of Ch. VI §6.4 (Valenzano et al. 2014).
"""
from __future__ import annotations

import heapq
import itertools
from typing import Any, Callable, Hashable

import numpy as np


class Frontier:
    """OPEN: states by key with a priority (smaller pops first) and O(1) uniform random removal."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, float, int, Hashable]] = []
        self._priority: dict[Hashable, tuple[float, float]] = {}
        self._members: list[Hashable] = []
        self._slot: dict[Hashable, int] = {}
        self._counter = itertools.count()

    def __len__(self) -> int:
        return len(self._members)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._slot

    def push(self, key: Hashable, priority: float, tie: float = 0.0) -> None:
        """Insert ``key`` or update its priority."""
        if key not in self._slot:
            self._slot[key] = len(self._members)
            self._members.append(key)
        self._priority[key] = (priority, tie)
        heapq.heappush(self._heap, (priority, tie, next(self._counter), key))

    def _discard(self, key: Hashable) -> None:
        slot = self._slot.pop(key)
        last = self._members.pop()
        if last != key:
            self._members[slot] = last
            self._slot[last] = slot
        del self._priority[key]

    def pop(self) -> Hashable:
        """Remove and return the key with the smallest priority."""
        while True:
            priority, tie, _, key = heapq.heappop(self._heap)
            if self._priority.get(key) == (priority, tie):
                self._discard(key)
                return key

    def random_pick(self, rng: np.random.Generator) -> Hashable:
        """Remove and return a uniformly random member."""
        key = self._members[int(rng.integers(len(self._members)))]
        self._discard(key)
        return key

    def rebuild(self, priority_of: Callable[[Hashable], tuple[float, float] | None]) -> None:
        """Recompute every priority; members whose new priority is ``None`` are pruned."""
        members = list(self._members)
        self.__init__()  # type: ignore[misc]
        for key in members:
            value = priority_of(key)
            if value is not None:
                self.push(key, *value)


class SearchNode:
    """Book-keeping of one state: g, h, predecessor edge and that edge's cost.

    ``g`` is the cost of the path by which the state was last reached; when an
    ancestor is reached more cheaply later, ``g`` stays until the state is
    reached again, while the parent pointers already trace the cheaper path:
    the cost of the path they trace is the sum of ``edge_cost`` along it.
    """

    __slots__ = ("state", "g", "h", "parent", "edge", "edge_cost")

    def __init__(self, state: Any, g: float, h: float, parent: Hashable | None, edge: Any,
                 edge_cost: float = 0.0) -> None:
        self.state = state
        self.g = g
        self.h = h
        self.parent = parent
        self.edge = edge
        self.edge_cost = edge_cost
