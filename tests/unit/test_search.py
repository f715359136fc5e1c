"""ANA* (Algorithm 1), A* and weighted A* on small explicit graphs."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.interfaces import SearchLimits
from clamber.search import AnaStar, AStar, WeightedAStar
from tests.graphs import GridGraph


class _Context:
    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)


def _search(cls, graph, **options):  # type: ignore[no-untyped-def]
    config = cls.Config(**options)
    return cls(config, _Context()).search(graph, SearchLimits(time_limit=60.0))


@pytest.mark.parametrize("seed", range(8))
def test_ana_star_is_optimal_once_exhausted(seed: int) -> None:
    graph = GridGraph(9, seed)
    optimum = graph.optimal_cost()
    result = _search(AnaStar, graph)
    if math.isinf(optimum):
        assert result.best is None and result.reason == "exhausted"
        return
    assert result.reason == "exhausted"
    assert result.best is not None
    assert result.best.cost == pytest.approx(optimum)
    costs = [s.cost for s in result.solutions]
    assert costs == sorted(costs, reverse=True) and len(set(costs)) == len(costs)  # strictly improving
    times = [s.time_s for s in result.solutions]
    assert times == sorted(times)


@pytest.mark.parametrize("seed", range(4))
def test_ana_star_with_epsilon_greedy_keeps_optimality(seed: int) -> None:
    graph = GridGraph(8, seed)
    optimum = graph.optimal_cost()
    result = _search(AnaStar, graph, epsilon=0.3)
    if math.isfinite(optimum):
        assert result.best.cost == pytest.approx(optimum)


def test_ana_star_same_seed_same_solutions() -> None:
    runs = [_search(AnaStar, GridGraph(8, 3), epsilon=0.2) for _ in range(2)]
    assert [s.cost for s in runs[0].solutions] == [s.cost for s in runs[1].solutions]
    assert [s.states for s in runs[0].solutions] == [s.states for s in runs[1].solutions]


def test_ana_star_stop_at_first() -> None:
    result = _search(AnaStar, GridGraph(8, 1), stop_at_first=True)
    assert len(result.solutions) == 1 and result.reason == "first_solution"


@pytest.mark.parametrize("seed", range(6))
def test_astar_optimal_and_weighted_bounded(seed: int) -> None:
    graph = GridGraph(9, seed)
    optimum = graph.optimal_cost()
    if math.isinf(optimum):  # disconnected: both searches exhaust the graph without a solution
        for algorithm in (AStar, WeightedAStar):
            result = _search(algorithm, graph)
            assert result.reason == "exhausted" and not result.solutions
        return
    assert _search(AStar, graph).best.cost == pytest.approx(optimum)
    weighted = _search(WeightedAStar, graph, weight=2.0).best.cost
    assert optimum - 1e-9 <= weighted <= 2.0 * optimum + 1e-9


def test_path_is_consistent_with_edges() -> None:
    graph = GridGraph(7, 2, blocked=0.0)
    best = _search(AnaStar, graph).best
    assert best.states[0] == graph.start and best.states[-1] == graph.goal
    assert len(best.edges) == len(best.states) - 1
    assert sum(e.cost for e in best.edges) == pytest.approx(best.cost)


def test_expansion_limit_and_interrupt() -> None:
    graph = GridGraph(30, 0, blocked=0.0)
    algorithm = AnaStar(AnaStar.Config(), _Context())
    result = algorithm.search(graph, SearchLimits(time_limit=60.0, max_expansions=5))
    assert result.reason == "expansion_limit" and result.expansions == 5
    limits = SearchLimits(time_limit=60.0)
    limits.stop.set()
    result = algorithm.search(GridGraph(30, 0, blocked=0.0), limits)
    assert result.reason == "interrupted" and result.expansions == 0


def test_time_limit_is_a_stop_reason() -> None:
    graph = GridGraph(40, 0, blocked=0.0)
    result = AnaStar(AnaStar.Config(), _Context()).search(graph, SearchLimits(time_limit=1e-9))
    assert result.reason == "time_limit"
