"""A* and weighted A*: best-first on f = g + w·h, stopping at the first goal popped.

A state of h = +inf is pruned only when the problem's heuristic declares its
infinity sound (:meth:`SearchRun.hopeless`); otherwise it is expanded after
every state of finite f, so ``exhausted`` always means no path exists.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from clamber.interfaces.base import StrategyConfig
from clamber.interfaces.search import SearchResult
from clamber.search.base import GraphSearch, SearchRun
from clamber.search.frontier import Frontier, SearchNode
from clamber.interfaces.options import option


@dataclass
class AStarConfig(StrategyConfig):
    name: str = "astar"


@dataclass
class WeightedAStarConfig(StrategyConfig):
    """Weighted A*: f = g + weight·h; a solution costs at most ``weight`` × optimal (admissible h)."""

    name: str = "weighted_astar"
    weight: float = option(2.0, ge=1)


class AStar(GraphSearch):
    """A* (Hart, Nilsson, Raphael 1968): optimal for admissible heuristics; not anytime."""

    Config = AStarConfig
    weight = 1.0

    def run(self, run: SearchRun) -> SearchResult:
        weight = float(getattr(self.config, "weight", self.weight))
        if weight < 1.0:
            from clamber.errors import InputError

            raise InputError(f"search.weight must be >= 1, got {weight}")
        nodes = run.nodes
        open_ = Frontier()
        start = nodes[run.start_key]
        if run.hopeless(start):  # a sound h(start) = +inf proves the goal unreachable
            return run.result("exhausted")
        open_.push(run.start_key, *self.priority(start, weight))
        while len(open_):
            reason = run.stop_reason()
            if reason is not None:
                return run.result(reason)
            key = open_.pop()
            node = nodes[key]
            if run.problem.is_goal(node.state):
                run.record_solution(key)
                return run.result("first_solution")
            for child_key, child in run.successors(key):
                if not run.hopeless(child):
                    open_.push(child_key, *self.priority(child, weight))
        return run.result("exhausted")

    def suboptimality_bound(self) -> float:
        """A*: 1 (optimal at the first goal popped); weighted A*: its weight (Pohl 1970)."""
        return float(getattr(self.config, "weight", self.weight))

    @staticmethod
    def priority(node: SearchNode, weight: float) -> tuple[float, float]:
        """(f, tie) = (g + w·h, h); a state of h = +inf that is not pruned comes last, by g."""
        if node.h == math.inf:
            return math.inf, node.g
        return node.g + weight * node.h, node.h


class WeightedAStar(AStar):
    """Weighted A* (Pohl 1970) behind the same interface."""

    Config = WeightedAStarConfig
