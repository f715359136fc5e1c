"""One contract test per interface, run against every registered implementation."""
from __future__ import annotations

import pytest

from clamber import testing
from clamber.registry import build_registry
from tests.graphs import GridGraph

REGISTRY = build_registry()


@pytest.fixture(scope="module")
def context():  # type: ignore[no-untyped-def]
    return testing.small_context()


def _names(group: str) -> list[str]:
    return REGISTRY.names(group)


@pytest.mark.parametrize("name", _names("transition"))
def test_transition_model_contract(name: str, context) -> None:  # type: ignore[no-untyped-def]
    testing.check_transition_model(REGISTRY.get("transition", name).cls, context)


@pytest.mark.parametrize("name", _names("feasibility"))
def test_feasibility_contract(name: str, context) -> None:  # type: ignore[no-untyped-def]
    testing.check_feasibility_checker(REGISTRY.get("feasibility", name).cls, context)


@pytest.mark.parametrize("name", _names("edge_cost"))
def test_edge_cost_contract(name: str, context) -> None:  # type: ignore[no-untyped-def]
    testing.check_edge_cost(REGISTRY.get("edge_cost", name).cls, context)


@pytest.mark.parametrize("name", _names("heuristic"))
def test_heuristic_contract(name: str, context) -> None:  # type: ignore[no-untyped-def]
    testing.check_heuristic(REGISTRY.get("heuristic", name).cls, context)


@pytest.mark.parametrize("name", _names("search"))
@pytest.mark.parametrize("seed", range(3))
def test_search_contract(name: str, seed: int) -> None:
    """Each registered search on a grid and on 150 random multigraphs, against exhaustive Dijkstra."""
    graph = GridGraph(8, seed, blocked=0.1)
    optimum = graph.optimal_cost()
    testing.check_search_algorithm(REGISTRY.get("search", name).cls, GridGraph(8, seed, blocked=0.1), optimum,
                                   graphs=150, seed=seed)
