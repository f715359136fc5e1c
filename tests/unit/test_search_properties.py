"""Properties of A*, weighted A* and ANA* on random small multigraphs, against Bellman–Ford.

The graphs have parallel arcs (several edges to one child in one expansion),
zero-cost arcs, self-loops and dead ends; the heuristic is admissible
(h* times a per-node factor in [0, 1], so usually inconsistent) and +inf
exactly where the goal is unreachable. The optimum is computed here by
Bellman–Ford, independently of the searches and of clamber.testing.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clamber.interfaces import SearchLimits
from clamber.search import AnaStar, AStar, WeightedAStar
from clamber.testing.search import ExplicitGraph, check_solution_path, issue_graph

SETTINGS = settings(max_examples=150, deadline=None)


def bellman_ford(n: int, arcs: list[tuple[int, int, float]], sources: set[int], reverse: bool = False) -> np.ndarray:
    """Shortest distances from ``sources`` (to them, with ``reverse``) by relaxing every arc n times."""
    dist = np.full(n, math.inf)
    dist[list(sources)] = 0.0
    for _ in range(n):
        for u, v, w in arcs:
            a, b = (v, u) if reverse else (u, v)
            if dist[a] + w < dist[b]:
                dist[b] = dist[a] + w
    return dist


@st.composite
def graphs(draw, sound_infinity: bool = True):  # type: ignore[no-untyped-def]
    n = draw(st.integers(2, 8))
    node = st.integers(0, n - 1)
    weight = st.one_of(st.just(0.0), st.sampled_from([1.0, 2.0, 5.0]),
                       st.floats(0.0, 10.0, allow_nan=False, allow_infinity=False))
    arcs = draw(st.lists(st.tuples(node, node, weight), max_size=4 * n))
    if arcs:  # parallel arcs: copies of drawn arcs with other costs
        copies = draw(st.lists(st.tuples(st.integers(0, len(arcs) - 1), weight), max_size=n))
        arcs += [(arcs[i][0], arcs[i][1], w) for i, w in copies]
    arcs = [arcs[i] for i in draw(st.permutations(range(len(arcs))))]
    goals = draw(st.sets(st.integers(1, n - 1), min_size=1, max_size=3))
    h_star = bellman_ford(n, arcs, goals, reverse=True)
    factors = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n)))
    h = h_star.copy()
    finite = np.isfinite(h_star)
    h[finite] *= factors[finite]
    if not sound_infinity:  # unproven +inf on reachable nodes too
        lies = np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n)))
        h[lies] = math.inf
    graph = ExplicitGraph(n, arcs, goals, h, sound_infinity=sound_infinity)
    return graph, float(bellman_ford(n, arcs, {0})[sorted(goals)].min())


class _Context:
    rng = np.random.default_rng(0)


def _search(cls, graph, **options):  # type: ignore[no-untyped-def]
    return cls(cls.Config(**options), _Context()).search(graph, SearchLimits(time_limit=30.0))


@SETTINGS
@given(graphs())
def test_astar_returns_the_dijkstra_optimum(case) -> None:  # type: ignore[no-untyped-def]
    graph, optimum = case
    result = _search(AStar, graph)
    check_solution_path(graph, result)
    if math.isinf(optimum):
        assert result.best is None and result.reason == "exhausted"
    else:
        assert result.reason == "first_solution"
        assert result.best.cost == pytest.approx(optimum, abs=1e-9)


@SETTINGS
@given(graphs(), st.sampled_from([0.0, 0.3]))
def test_ana_star_exhausted_is_the_dijkstra_optimum(case, epsilon: float) -> None:  # type: ignore[no-untyped-def]
    graph, optimum = case
    result = _search(AnaStar, graph, epsilon=epsilon)
    check_solution_path(graph, result)
    assert result.reason == "exhausted"
    if math.isinf(optimum):
        assert result.best is None
    else:
        assert result.best.cost == pytest.approx(optimum, abs=1e-9)
        costs = [s.cost for s in result.solutions]
        assert costs == sorted(costs, reverse=True)


@SETTINGS
@given(graphs(), st.floats(1.0, 4.0))
def test_weighted_astar_within_weight_times_optimum(case, weight: float) -> None:  # type: ignore[no-untyped-def]
    graph, optimum = case
    result = _search(WeightedAStar, graph, weight=weight)
    check_solution_path(graph, result)
    if math.isinf(optimum):
        assert result.best is None
    else:
        assert optimum - 1e-9 <= result.best.cost <= weight * optimum + 1e-9


@SETTINGS
@given(graphs(sound_infinity=False), st.sampled_from([AStar, AnaStar]))
def test_unproven_infinity_never_hides_a_path(case, cls) -> None:  # type: ignore[no-untyped-def]
    """h = +inf from a heuristic without sound_infinity: states are still expanded (last)."""
    graph, optimum = case
    result = _search(cls, graph)
    check_solution_path(graph, result)
    assert (result.best is not None) == math.isfinite(optimum)


@pytest.mark.parametrize("cls", [AStar, AnaStar, WeightedAStar])
def test_issue_graph_parallel_edges(cls) -> None:  # type: ignore[no-untyped-def]
    """S→A costs 1 and 5: the cheaper wins, and B keeps its own h (A* and ANA* returned 6)."""
    result = _search(cls, issue_graph())
    assert result.best.cost == 2.0
    assert [s for s in result.best.states] == [0, 1, 3]
    assert result.reason == ("exhausted" if cls is AnaStar else "first_solution")


@pytest.mark.parametrize("cls", [AStar, AnaStar])
@pytest.mark.parametrize("sound", [True, False])
def test_infinite_start_heuristic_respects_the_flag(cls, sound: bool) -> None:  # type: ignore[no-untyped-def]
    """h(start) = +inf ends the search at once only for a sound-infinity heuristic."""
    graph = ExplicitGraph(3, [(0, 1, 1.0), (1, 2, 1.0)], {2}, [math.inf, 1.0, 0.0], sound_infinity=sound)
    result = _search(cls, graph)
    if sound:  # the heuristic lied, but it declared its +inf a proof: no expansion at all
        assert result.best is None and result.reason == "exhausted" and result.expansions == 0
    else:
        assert result.best is not None and result.best.cost == 2.0


def test_a_first_solution_costs_the_path_it_returns_after_its_ancestor_is_re_parented() -> None:
    """0→1→A costs 6, 0→2→A costs 2, then A→B→G. With ε = 0.9 ANA* often reaches G through the dear route,
    then finds the cheap route to A (A is re-parented) and pops G before A is expanded again: the path it
    returns runs through 2, and its cost is that path's (4), not G's stale g (8)."""
    arcs = [(0, 1, 1.0), (1, 3, 5.0), (0, 2, 1.0), (2, 3, 1.0), (3, 4, 1.0), (4, 5, 1.0)]
    routes = set()
    for seed in range(200):
        class Seeded:
            rng = np.random.default_rng(seed)

        graph = ExplicitGraph(6, arcs, {5}, [0.0] * 6)
        config = AnaStar.Config(epsilon=0.9, stop_at_first=True)
        result = AnaStar(config, Seeded()).search(graph, SearchLimits(time_limit=5.0))
        check_solution_path(graph, result)
        first = result.solutions[0]
        routes.add((first.states[1], first.cost))
    assert routes == {(1, 8.0), (2, 4.0)}
