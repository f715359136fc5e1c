"""The Euclidean heuristic (Eq. 3.3, admissible variant) never overestimates on a small contact graph."""
from __future__ import annotations

import numpy as np
import pytest

from clamber.builtin.pfs import ContactGraph
from clamber.builtin.transition import ContactProjection
from clamber.interfaces import Heuristic, PlanningContext, SearchLimits
from clamber.model.robot import load_robot
from clamber.scenes import load_scene
from clamber.search import AStar
from clamber.builtin.distance.cost import DistanceCost
from clamber.builtin.distance.euclidean import Euclidean
from clamber.builtin.quasistatic.checker import QuasiStatic


class ZeroHeuristic(Heuristic):
    Config = Euclidean.Config

    def estimate(self, states):  # type: ignore[no-untyped-def]
        return np.zeros(len(states))


def _graph(heuristic_cls):  # type: ignore[no-untyped-def]
    environment = load_scene("flat")
    environment.goal = type(environment.goal)(np.array([0.9, 0.0, 0.0]), 0.15)
    context = PlanningContext(environment, load_robot("talos"))
    transitions = ContactProjection(ContactProjection.Config(step_x=[0.0, 0.2, 0.4], step_y=[0.2],
                                                             step_yaw_deg=[0.0], palms=False), context)
    return ContactGraph(context, transitions, [QuasiStatic(QuasiStatic.Config(), context)],
                        [DistanceCost(DistanceCost.Config(), context)],
                        heuristic_cls(heuristic_cls.Config(), context)), context


def test_euclidean_never_overestimates_along_optimal_path() -> None:
    graph, context = _graph(ZeroHeuristic)
    result = AStar(AStar.Config(), context).search(graph, SearchLimits(time_limit=120.0))
    assert result.best is not None
    euclidean = Euclidean(Euclidean.Config(), context)
    remaining = result.best.cost
    for state, edge in zip(result.best.states, (*result.best.edges, None)):
        assert float(euclidean.estimate([state])[0]) <= remaining + 1e-9
        if edge is not None:
            remaining -= edge.cost
    assert remaining == pytest.approx(0.0, abs=1e-9)
    guided, _ = _graph(Euclidean)
    guided_result = AStar(AStar.Config(), context).search(guided, SearchLimits(time_limit=120.0))
    assert guided_result.best.cost == pytest.approx(result.best.cost)
