"""Eq. 6.7's grid heuristic computes its free and hole cells once per environment geometry, not per goal."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from clamber.builtin.distance.dijkstra import DijkstraGrid
from clamber.formats.environment import environment_from_document
from clamber.interfaces import PlanningContext
from clamber.model.collision import CollisionWorld
from clamber.model.robot import load_robot
from clamber.model.types import Goal
from clamber.scenes import load_scene, scene_document

ROBOT = load_robot("talos")


def grid(environment) -> DijkstraGrid:  # type: ignore[no-untyped-def]
    return DijkstraGrid(DijkstraGrid.Config(), PlanningContext(environment, ROBOT, 0))


def test_a_new_goal_reuses_the_cells_and_a_moved_surface_recomputes_them() -> None:
    environment = load_scene("walk_flat_with_wall", 0)
    first = grid(environment)
    elsewhere = dataclasses.replace(environment, goal=Goal(np.array([0.3, 0.2, 0.0]), 0.2))
    second = grid(elsewhere)
    assert second.free is first.free and second.hole is first.hole          # shared, not recomputed
    assert not first.free.flags.writeable
    fresh_free, fresh_hole = first._cells(CollisionWorld(environment))
    assert np.array_equal(fresh_free, first.free) and np.array_equal(fresh_hole, first.hole)
    assert not np.array_equal(second.distance, first.distance)               # the goals still differ

    document = scene_document("walk_flat_with_wall", 0)
    wall = next(i for i, s in enumerate(document["surfaces"]) if s["kind"] == "wall")
    document["surfaces"][wall]["vertices"] = [[x, y - 0.4, z] for x, y, z in document["surfaces"][wall]["vertices"]]
    moved = grid(environment_from_document(document, "moved wall"))
    assert moved.free is not first.free


def cells_one_by_one(heuristic: DijkstraGrid, world: CollisionWorld) -> tuple[np.ndarray, np.ndarray]:
    """The cells as the grid first computed them: a cell at a time, ``project_down`` at its centre and its four
    half-cell corners, one ``box_collides`` per heading."""
    import math

    config, index = heuristic.config, heuristic.context.environment.index
    nx, ny, nt = heuristic.shape
    free, hole = np.zeros(heuristic.shape, dtype=bool), np.zeros((nx, ny), dtype=bool)
    box, r = np.array(config.box, dtype=float), config.resolution / 2.0
    for i in range(nx):
        for j in range(ny):
            x, y = heuristic.origin + (np.array([i, j]) + 0.5) * config.resolution
            heights = [h.distance for dx, dy in ((0, 0), (r, r), (r, -r), (-r, r), (-r, -r))
                       for h in index.project_down(x + dx, y + dy)[:1]]
            if not heights:
                hole[i, j] = True
                continue
            centre_z = max(heights) + config.box_clearance + box[2] / 2.0
            for k in range(nt):
                c, s = math.cos(2.0 * math.pi * k / nt), math.sin(2.0 * math.pi * k / nt)
                rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
                free[i, j, k] = not world.box_collides(box, rotation, np.array([x, y, centre_z]))
    return free, hole


@pytest.mark.parametrize("scene, seed", [("walk_flat_with_wall", 0), ("rubble_corridor", 1), ("wide_gap", 0)])
def test_the_batched_cells_equal_the_cell_by_cell_computation(scene: str, seed: int) -> None:
    environment = load_scene(scene, seed)
    heuristic = grid(environment)
    world = CollisionWorld(environment)
    free, hole = cells_one_by_one(heuristic, world)
    assert np.array_equal(heuristic.hole, hole)
    assert np.array_equal(heuristic.free, free), int((heuristic.free != free).sum())
    assert free.any() and (~free).any()
