"""The settings chosen for Ch. IV's random-surface family (issue 10): 8-edge friction pyramids, the preset."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.app.cli import compose
from clamber.interfaces import PlanningContext
from clamber.model.geometry import frame_from_normal_and_heading
from clamber.model.robot import load_robot
from clamber.model.types import Contact, Stance
from clamber.scenes import load_scene
from clamber.scenes._build import deg


def one_foot_on_slope(context: PlanningContext, tilt: float, heading: float) -> Stance:
    """A left foot on a plane tilted by ``tilt`` about the world x axis, facing ``heading``."""
    normal = np.array([0.0, -math.sin(tilt), math.cos(tilt)])
    return Stance({"left_foot": Contact("left_foot", np.zeros(3), frame_from_normal_and_heading(normal, heading), 0)})


@pytest.mark.parametrize("edges, stands", [(4, False), (8, True)])
def test_one_foot_on_a_24_degree_slope_turned_45_degrees(edges: int, stands: bool) -> None:
    """μ = 0.5: the slope holds a foot up to atan(μ) = 26.6° (exact cone); the 4-edge pyramid along the
    contact axes holds only atan(μ/√2) = 19.5° along its diagonals, the 8-edge one atan(μ cos 22.5°) = 24.8°."""
    context = PlanningContext(load_scene("flat"), load_robot("talos"), 0, friction_edges=edges)
    assert context.environment.surfaces[0].friction == 0.5
    polygon = context.support_polygons(one_foot_on_slope(context, deg(24.0), deg(45.0)))
    assert (len(polygon) >= 3) == stands


def test_the_planner_uses_8_edge_pyramids_by_default() -> None:
    context = PlanningContext(load_scene("flat"), load_robot("talos"), 0)
    assert context.friction_edges == 8 and context.support_polygons.edges == 8


def test_the_ch4_preset_carries_the_chosen_strategies() -> None:
    cfg, _ = compose(["experiment=ch4_random_surfaces"])
    assert cfg.heuristic.name == "foothold_grid"
    assert cfg.search.name == "weighted_astar" and cfg.search.weight == 4.0
    assert cfg.heuristic.dead_end == 20.0 and cfg.heuristic.w_palm == 1.0
    assert float(cfg.time_limit) == 60.0 and list(cfg.bench.scenes) == ["random_surfaces"]
    assert int(cfg.bench.seeds) == 20
