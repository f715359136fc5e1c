"""A* and weighted A*: best-first on f = g + w·h, stopping at the first goal popped."""
from __future__ import annotations

from dataclasses import dataclass

from clamber.interfaces.base import StrategyConfig
from clamber.interfaces.search import SearchResult
from clamber.search.base import GraphSearch, SearchRun
from clamber.search.frontier import Frontier


@dataclass
class AStarConfig(StrategyConfig):
    name: str = "astar"


@dataclass
class WeightedAStarConfig(StrategyConfig):
    """Weighted A*: f = g + weight·h; a solution costs at most ``weight`` × optimal (admissible h)."""

    name: str = "weighted_astar"
    weight: float = 2.0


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
        open_.push(run.start_key, start.g + weight * start.h, start.h)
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
                open_.push(child_key, child.g + weight * child.h, child.h)
        return run.result("exhausted")


class WeightedAStar(AStar):
    """Weighted A* (Pohl 1970) behind the same interface."""

    Config = WeightedAStarConfig
