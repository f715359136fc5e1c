"""One contract test per interface, run against every registered implementation."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from clamber import testing
from clamber.builtin.distance.dijkstra import DijkstraGrid
from clamber.builtin.transition import ContactProjection
from clamber.formats.environment import environment_from_document
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.scenes._build import box_top, document, foot_stance, goal, ground
from clamber.testing.search import check_sound_infinity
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


@pytest.mark.parametrize("name", _names("capturability"))
def test_capturability_model_contract(name: str, context) -> None:  # type: ignore[no-untyped-def]
    testing.check_capturability_model(REGISTRY.get("capturability", name).cls, context)


@pytest.mark.parametrize("name", _names("traversability"))
def test_traversability_model_contract(name: str) -> None:
    testing.check_traversability_model(REGISTRY.get("traversability", name).cls)


@pytest.mark.parametrize("name", _names("plan_library"))
def test_plan_library_contract(name: str, context, tmp_path) -> None:  # type: ignore[no-untyped-def]
    cls = REGISTRY.get("plan_library", name).cls
    made = iter(range(10))

    def fresh():  # type: ignore[no-untyped-def]
        fields = {f.name for f in dataclasses.fields(cls.Config)}
        options = {"path": str(tmp_path / f"library_{next(made)}.sqlite")} if "path" in fields else {}
        return cls(cls.Config(**options), context)

    testing.check_plan_library(fresh, environment_from_document)


@pytest.mark.parametrize("name", _names("segmenter"))
def test_segmenter_contract(name: str) -> None:
    testing.check_segmenter(REGISTRY.get("segmenter", name).cls)


@pytest.mark.parametrize("name", _names("search"))
@pytest.mark.parametrize("seed", range(3))
def test_search_contract(name: str, seed: int) -> None:
    """Each registered search on a grid and on 150 random multigraphs, against exhaustive Dijkstra."""
    graph = GridGraph(8, seed, blocked=0.1)
    optimum = graph.optimal_cost()
    testing.check_search_algorithm(REGISTRY.get("search", name).cls, GridGraph(8, seed, blocked=0.1), optimum,
                                   graphs=150, seed=seed)


def gap_context(gap: float) -> PlanningContext:
    """Two 0.8 m × 0.8 m platforms ``gap`` m apart along X; start on the first, goal on the second."""
    surfaces = [ground(box_top(-0.3, 0.4, -0.4, 0.4)), ground(box_top(0.4 + gap, 1.2 + gap, -0.4, 0.4))]
    scene = document(f"gap_{gap}", surfaces, foot_stance(), goal(0.8 + gap, 0.0, 0.0))
    return PlanningContext(environment_from_document(scene), load_robot("talos"), 0)


def gap_steps(context: PlanningContext, longest: float) -> ContactProjection:
    """A small foot-only step set (no turns, no palms) whose longest forward offset is ``longest``."""
    steps = [x for x in (-0.2, 0.0, 0.2, 0.4, 0.55, 0.72) if x <= longest]
    config = ContactProjection.Config(step_x=steps, step_y=[0.18, 0.24], step_yaw_deg=[0.0], palms=False)
    return ContactProjection(config, context)


# (gap m, longest forward step m, whether the exhaustive search crosses it)
GAPS = [(0.35, 0.72, True), (0.55, 0.72, True), (0.7, 0.4, False), (1.2, 0.72, False)]


@pytest.mark.parametrize("name", _names("heuristic"))
@pytest.mark.parametrize("gap, longest, crossable", GAPS)
def test_heuristic_infinity_claims_agree_with_exhaustive_search(name: str, gap: float, longest: float,
                                                                 crossable: bool) -> None:
    """A sound +inf is never on a path the transition model can take, and h(start) = +inf means no path."""
    context = gap_context(gap)
    cls = REGISTRY.get("heuristic", name).cls
    h_start, path = check_sound_infinity(cls(cls.Config(), context), gap_steps(context, longest), context)
    assert (path is not None) == crossable
    if name == "dijkstra_grid":  # bound to a model with stride_max, its +inf is a proof
        heuristic = cls(cls.Config(), context)
        assert heuristic.sound_infinity is False  # unbound: no proof
        heuristic.bind(gap_steps(context, longest))
        assert heuristic.sound_infinity is True
        assert math.isfinite(h_start) == crossable
        start = context.environment.start
        # the grid itself joins the platforms where a stride crosses the gap (not only the fallback)
        assert math.isfinite(heuristic.grid_distance(start.feet_midpoint[:2], start.heading)) == crossable
        for state in path.states if path is not None else ():  # the mid-point astride the gap too
            assert math.isfinite(heuristic.grid_distance(state.stance.feet_midpoint[:2], state.stance.heading))


def test_sound_infinity_check_catches_a_false_claim() -> None:
    class Hopeless(DijkstraGrid):
        def estimate(self, states):  # type: ignore[no-untyped-def]
            return np.full(len(states), math.inf)

    context = gap_context(0.35)
    with pytest.raises(AssertionError, match="declared sound"):
        check_sound_infinity(Hopeless(Hopeless.Config(), context), gap_steps(context, 0.72), context)
