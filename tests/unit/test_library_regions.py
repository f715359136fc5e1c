"""Contact regions of §4.5.1: a greedy disk cover of the admissible area, start and goal regions."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.formats.environment import environment_from_document
from clamber.model.robot import load_robot
from clamber_library.regions import DENSITY_MIN, compute_regions, contact_regions, cover_polygon, effector_radius

ROBOT = load_robot("talos")
Y = [0.0, 0.0, 0.0, 1.0]


def _document(surfaces, start=((0.5, 0.6, 0.0), (0.5, 0.4, 0.0)), goal=(0.5, 0.5, 0.0), radius=0.3, boxes=()):
    return {"format": "clamber.environment/1", "name": "regions_test", "friction": 0.7, "surfaces": surfaces,
            "start": {"left_foot": {"position": list(start[0]), "quaternion": Y},
                      "right_foot": {"position": list(start[1]), "quaternion": Y}},
            "goal": {"position": list(goal), "radius": radius},
            **({"obstacles": [{"center": list(c), "size": list(s), "quaternion": Y} for c, s in boxes]}
               if boxes else {})}


def _square(x0, y0, side, z=0.0, kind="ground"):
    return {"vertices": [[x0, y0, z], [x0 + side, y0, z], [x0 + side, y0 + side, z], [x0, y0 + side, z]],
            "kind": kind}


FLOOR = environment_from_document(_document([_square(0.0, 0.0, 1.0)]))


def test_flat_floor_is_covered_by_disks_inside_the_admissible_square() -> None:
    regions = compute_regions(FLOOR, ROBOT)
    radius = effector_radius(ROBOT, ("left_foot", "right_foot"))
    assert radius == pytest.approx(0.5 * math.hypot(0.2, 0.12))
    feet = regions.effectors[:, 0]
    assert feet.all() == regions.effectors[:, 1].all() and not regions.effectors[:, 2:].any()  # no palm on ground
    centres, radii = regions.centres[feet], regions.radii[feet]
    assert np.allclose(centres[:, 2], 0.0) and np.allclose(regions.normals, [0.0, 0.0, 1.0])
    # every disk lies in the floor shrunk by the foot's half diagonal
    assert np.all(np.minimum(centres[:, :2], 1.0 - centres[:, :2]).min(axis=1) - radii >= radius - 1e-12)
    # the union covers the admissible square [r, 1 - r]²: >= 95 % inside a disk, all but 0.1 % within d_cr,min
    grid = np.linspace(radius, 1.0 - radius, 201)
    points = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    gap = np.min(np.hypot(points[:, None, 0] - centres[None, :, 0], points[:, None, 1] - centres[None, :, 1])
                 - radii[None, :], axis=1)
    assert np.mean(gap <= 1e-12) >= 0.95
    assert np.mean(gap <= DENSITY_MIN) >= 0.999
    assert radii.max() == pytest.approx(0.5 - radius, abs=0.03)   # the largest disk, within a grid step of the best


def test_a_stone_barely_larger_than_the_foot_gets_a_refined_region() -> None:
    radius = effector_radius(ROBOT, ("left_foot", "right_foot"))
    side = 2.0 * radius + 0.016          # admissible: a 16 mm square, below the 30 mm grid
    env = environment_from_document(_document([_square(0.0, 0.0, 1.0), _square(3.0, 0.0, side, z=0.1)]))
    regions = compute_regions(env, ROBOT)
    stone = regions.surfaces == 1
    assert stone.any()
    assert regions.radii[stone].max() == pytest.approx(0.008, abs=0.003)
    assert np.all(np.abs(regions.centres[stone, :2] - (3.0 + side / 2, side / 2)).max(axis=1) + regions.radii[stone]
                  <= side / 2 - radius + 1e-12)


def test_palms_use_walls_feet_use_ground_any_serves_both() -> None:
    wall = {"vertices": [[2.0, 1.0, 0.0], [2.0, 0.0, 0.0], [2.0, 0.0, 1.0], [2.0, 1.0, 1.0]], "kind": "wall"}
    env = environment_from_document(_document([_square(0.0, 0.0, 1.0), wall, _square(3.0, 0.0, 1.0, kind="any")]))
    regions = compute_regions(env, ROBOT)
    on = {s: regions.effectors[regions.surfaces == s] for s in range(3)}
    assert on[0][:, :2].all() and not on[0][:, 2:].any()
    assert on[1][:, 2:].all() and not on[1][:, :2].any()
    assert np.allclose(regions.normals[regions.surfaces == 1], [-1.0, 0.0, 0.0])
    both = on[2]
    assert both[:, :2].all(axis=1).any() and both[:, 2:].all(axis=1).any() and not (both.all(axis=1)).any()
    palm = effector_radius(ROBOT, ("left_hand", "right_hand"))
    assert regions.radii[(regions.surfaces == 1)].max() == pytest.approx(0.5 - palm, abs=0.03)


def test_start_and_goal_regions_are_bounded_by_edges_and_obstacles() -> None:
    env = environment_from_document(_document([_square(0.0, 0.0, 1.0)], start=((0.05, 0.6, 0.0), (0.05, 0.4, 0.0)),
                                              goal=(0.5, 0.5, 0.0), radius=0.3,
                                              boxes=[((0.5, 0.8, 0.5), (0.2, 0.2, 1.0))]))
    regions = compute_regions(env, ROBOT)
    assert regions.start_centre == pytest.approx([0.05, 0.5, 0.0])
    assert regions.start_radius == pytest.approx(0.05)               # the floor's edge at x = 0
    assert regions.goal_radius == pytest.approx(0.2)                 # the box's face at y = 0.7
    assert regions.start_feet == pytest.approx(np.array([[0.05, 0.6, 0.0], [0.05, 0.4, 0.0]]))
    floor = compute_regions(FLOOR, ROBOT)
    assert floor.start_radius == pytest.approx(0.1)   # the released code's 0.1 m
    assert floor.goal_radius == pytest.approx(0.3)    # the goal tolerance: a plan ending inside reaches the goal


def test_regions_are_cached_per_environment() -> None:
    first = contact_regions(FLOOR, ROBOT)
    assert contact_regions(FLOOR, ROBOT) is first
    copy = environment_from_document(FLOOR.document)
    assert contact_regions(copy, ROBOT) is not first


def test_cover_of_a_polygon_smaller_than_the_footprint_is_empty() -> None:
    a = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    b = np.full(4, 0.05)
    assert cover_polygon(a, b, np.array([[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]]), 0.1).shape \
        == (0, 3)


def test_regions_keep_the_link_box_clear_of_obstacles_and_surfaces_above() -> None:
    floor = {"vertices": [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.0, 0.0], [0.0, 1.0, 0.0]], "kind": "ground"}
    shelf = _square(1.4, 0.0, 0.6, z=0.1)                        # 0.1 m above the floor's end: in the box's height
    beside = _square(2.0, 0.0, 1.0)                              # coplanar neighbour: the box rests over it freely
    env = environment_from_document(_document([floor, shelf, beside], boxes=[((0.7, 0.5, 0.25), (0.2, 0.2, 0.5))]))
    regions = compute_regions(env, ROBOT, clear_of_obstacles=True)
    on_floor = regions.surfaces == 0
    centres, radii = regions.centres[on_floor], regions.radii[on_floor]
    box_radius = 0.5 * math.hypot(*ROBOT.end_effectors["left_foot"].link_box[:2])
    def to_rectangle(x0, x1, y0, y1):
        return np.hypot(np.maximum(np.maximum(x0 - centres[:, 0], centres[:, 0] - x1), 0.0),
                        np.maximum(np.maximum(y0 - centres[:, 1], centres[:, 1] - y1), 0.0))

    # every disk keeps the link box's half diagonal clear of the box [0.6, 0.8]² and the shelf [1.4, 2] × [0, 0.6]
    assert np.all(to_rectangle(0.6, 0.8, 0.4, 0.6) - radii >= box_radius - 1e-9)
    assert np.all(to_rectangle(1.4, 2.0, 0.0, 0.6) - radii >= box_radius - 1e-9)
    assert regions.radii[regions.surfaces == 2].max() >= 0.3      # the neighbour is not blocked by the floor
    plain = compute_regions(env, ROBOT)
    assert plain.centres[plain.surfaces == 0, 0].max() > 1.6      # the default surface-only cover ignores both
