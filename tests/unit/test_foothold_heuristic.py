"""The foothold-graph heuristic (clamber.builtin.distance.foothold) on small hand-built scenes."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.builtin.distance.foothold import FootholdGrid
from clamber.builtin.transition import ContactProjection
from clamber.formats.environment import environment_from_document
from clamber.interfaces import PlanningContext
from clamber.model.geometry import frame_from_normal_and_heading, frame_from_normal_up
from clamber.model.robot import load_robot
from clamber.model.types import Contact, State
from clamber.scenes._build import (
    box_top,
    deg,
    document,
    foot_stance,
    frame_polygon,
    goal,
    ground,
    rotation_rpy,
    vertical_wall,
    wall,
)

# A 30° tile: steeper than atan(μ = 0.5) = 26.6°, so no friction pyramid holds one foot on it.
STEEP = deg(30.0)
TILE = np.array([[-0.25, -0.25], [0.25, -0.25], [0.25, 0.25], [-0.25, 0.25]])


@pytest.fixture(scope="module")
def detour() -> PlanningContext:
    """Start patch, goal patch 1.4 m ahead; between them a steep tile on the straight line (surface 2)
    and a flat stone beside it (surface 3); a wall at y = +1.0 (surface 4)."""
    surfaces = [
        ground(box_top(-0.3, 0.3, -0.9, 0.9)),
        ground(box_top(1.15, 1.75, -0.9, 0.9)),
        ground(frame_polygon([0.72, 0.0, 0.1], rotation_rpy(roll=STEEP), TILE)),
        ground(frame_polygon([0.72, 0.62, 0.0], rotation_rpy(), TILE)),
        wall(vertical_wall(-0.3, 1.75, 1.0, 0.0, 2.0, facing=-1.0)),
    ]
    scene = document("detour", surfaces, foot_stance(), goal(1.45, 0.0, 0.0))
    return PlanningContext(environment_from_document(scene), load_robot("talos"), 0)


def bound(context: PlanningContext, **options) -> FootholdGrid:  # type: ignore[no-untyped-def]
    heuristic = FootholdGrid(FootholdGrid.Config(**options), context)
    heuristic.bind(ContactProjection(ContactProjection.Config(), context))
    return heuristic


def on_surface(context: PlanningContext, points: np.ndarray, index: int) -> np.ndarray:
    surface = context.environment.surfaces[index]
    lifted = np.column_stack([points[:, :2], np.zeros(len(points))])
    inside = []
    for p in lifted:  # the point's vertical projection onto the surface plane lies in the polygon
        n = surface.normal
        z = surface.origin[2] - ((p[0] - surface.origin[0]) * n[0] + (p[1] - surface.origin[1]) * n[1]) / n[2]
        inside.append(surface.inside_margin(np.array([p[0], p[1], z])) >= 0.0)
    return np.array(inside)


def foot(context: PlanningContext, name: str, xy: tuple[float, float], surface: int) -> Contact:
    plane = context.environment.surfaces[surface]
    n = plane.normal
    z = plane.origin[2] - ((xy[0] - plane.origin[0]) * n[0] + (xy[1] - plane.origin[1]) * n[1]) / n[2]
    return Contact(name, np.array([xy[0], xy[1], z]), frame_from_normal_and_heading(n, 0.0), surface)


def test_a_foothold_needs_a_surface_that_one_foot_can_stand_on(detour: PlanningContext) -> None:
    standing = bound(detour).footholds
    assert not on_surface(detour, standing, 2).any()   # the steep tile: no single-foot equilibrium
    assert on_surface(detour, standing, 3).sum() >= 20  # the flat stone
    anywhere = bound(detour, standable=False).footholds
    assert on_surface(detour, anywhere, 2).sum() >= 20  # the footprint fits it: balance is what excludes it


def test_the_chain_goes_round_what_cannot_hold_a_foot(detour: PlanningContext) -> None:
    heuristic = bound(detour)
    facing_tile, facing_stone = np.array([0.15, 0.0]), np.array([0.15, 0.5])
    goal = detour.environment.goal.position[:2]
    assert np.linalg.norm(facing_tile - goal) < np.linalg.norm(facing_stone - goal)  # straight line: the tile
    q_tile, q_stone = heuristic.foot_distance(np.array([facing_tile, facing_stone]))
    assert q_stone < q_tile  # the chain: via the stone
    assert q_tile >= np.linalg.norm(facing_tile - goal)  # never below the straight line
    q_tile_anywhere, q_stone_anywhere = bound(detour, standable=False).foot_distance(
        np.array([facing_tile, facing_stone]))
    assert q_tile_anywhere < q_stone_anywhere  # counting the steep tile, the straight line wins again


def test_a_stance_that_cannot_lift_a_foot_is_penalised(detour: PlanningContext) -> None:
    heuristic = bound(detour, dead_end=25.0)
    plain = bound(detour, dead_end=0.0)
    stance = detour.environment.start.replace(foot(detour, "left_foot", (0.5, 0.05), 2))
    # the left foot moved last onto the steep tile: the right foot would have to stand on it alone
    stuck, going = State(stance, last_moved="left_foot"), State(stance, last_moved="right_foot")
    assert heuristic.stuck(stuck) and not heuristic.stuck(going)
    assert heuristic.estimate([stuck])[0] == pytest.approx(plain.estimate([stuck])[0] + 25.0)
    assert heuristic.estimate([going])[0] == pytest.approx(plain.estimate([going])[0])


def test_palm_contacts_break_the_tie_between_otherwise_equal_stances(detour: PlanningContext) -> None:
    heuristic = bound(detour, w_palm=1.5)
    start = detour.environment.start
    wall_surface = detour.environment.surfaces[4]
    palm = Contact("left_hand", np.array([0.2, 1.0, 1.2]), frame_from_normal_up(wall_surface.normal), 4)
    h = heuristic.estimate([State(start), State(start.replace(palm), last_moved="left_hand")])
    assert h[1] - h[0] == pytest.approx(1.5)
    assert bound(detour, w_palm=0.0).estimate([State(start.replace(palm))])[0] == pytest.approx(h[0])


def test_goal_stances_are_zero_and_values_finite(detour: PlanningContext) -> None:
    heuristic = bound(detour, dead_end=25.0)
    at_goal = detour.environment.start
    for name, y in (("left_foot", 0.1), ("right_foot", -0.1)):
        at_goal = at_goal.replace(foot(detour, name, (1.45, y), 1))
    h = heuristic.estimate([State(at_goal), State(detour.environment.start)])
    assert h[0] == 0.0 and math.isfinite(h[1]) and h[1] > 0.0
