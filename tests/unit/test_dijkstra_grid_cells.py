"""Eq. 6.7's grid heuristic computes its free and hole cells once per environment geometry, not per goal."""
from __future__ import annotations

import dataclasses

import numpy as np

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
