"""A* and ANA* (exhausted) on a real planning case equal an exhaustive Dijkstra (Ch. III graph).

The contact graph of a small strip: the Fig. 3.1 transition model (no turns,
no palms, to keep the exhaustive search under a second), the quasi-static
checker and the Eq. 3.2 edge cost. Dijkstra is the same graph searched with
h = 0; A* and ANA* use the admissible Euclidean heuristic of Eq. 3.3.
"""
from __future__ import annotations

import pytest

from clamber.builtin.distance.cost import DistanceCost
from clamber.builtin.distance.euclidean import Euclidean
from clamber.builtin.pfs import ContactGraph
from clamber.builtin.quasistatic.checker import QuasiStatic
from clamber.builtin.transition import ContactProjection
from clamber.formats.environment import environment_from_document
from clamber.interfaces import PlanningContext, SearchLimits, StrategyConfig
from clamber.model.robot import load_robot
from clamber.scenes._build import box_top, document, foot_stance, goal, ground
from clamber.search import AnaStar, AStar
from clamber.testing.search import BlindHeuristic, check_solution_path


@pytest.fixture(scope="module")
def context() -> PlanningContext:
    scene = document("strip", [ground(box_top(-0.3, 1.0, -0.4, 0.4))], foot_stance(), goal(0.7, 0.0, 0.0, radius=0.15))
    return PlanningContext(environment_from_document(scene), load_robot("talos"), 0)


def _graph(context: PlanningContext, heuristic) -> ContactGraph:  # type: ignore[no-untyped-def]
    steps = ContactProjection.Config(step_x=[-0.1, 0.0, 0.1, 0.2, 0.3], step_y=[0.18, 0.24], step_yaw_deg=[0.0],
                                     palms=False)
    return ContactGraph(context, ContactProjection(steps, context), [QuasiStatic(QuasiStatic.Config(), context)],
                        [DistanceCost(DistanceCost.Config(), context)], heuristic)


def test_astar_and_ana_star_match_exhaustive_dijkstra(context: PlanningContext) -> None:
    blind = _graph(context, BlindHeuristic(StrategyConfig(name="blind"), context))
    dijkstra = AStar(AStar.Config(), context).search(blind, SearchLimits(time_limit=30.0))
    assert dijkstra.best is not None and dijkstra.reason == "first_solution"
    optimum = dijkstra.best.cost
    assert len(dijkstra.best.edges) >= 3  # a real multi-step plan, not a trivial one
    for cls, reason in ((AStar, "first_solution"), (AnaStar, "exhausted")):
        euclidean = Euclidean(Euclidean.Config(), context)
        assert euclidean.admissible
        graph = _graph(context, euclidean)
        result = cls(cls.Config(), context).search(graph, SearchLimits(time_limit=30.0))
        check_solution_path(graph, result)
        assert result.reason == reason
        assert result.best.cost == pytest.approx(optimum, rel=1e-9)
        assert result.expansions < dijkstra.expansions  # the heuristic guides
