"""A retrieved plan's contacts placed as PFS's transition model places them (Fig. 3.1): RA's second adaptation.

The region adaptation (:func:`clamber_library.adaptation.adapt`, §4.5.2) moves
each contact to its nearest contact region. On Ch. IV's environments, where
tilted quadrilaterals overlap and intersect, the nearest region can lie on a
surface that another one covers, or pull a footprint that fitted its surface
towards a disk centre into a neighbour; the feasibility checkers then reject
the plan (collision). This adaptation keeps each contact where the rigid
alignment put it and places it the way the contact-projection transition model
(:mod:`clamber.builtin.transition`) places a step:

* a foot is projected along world z onto the *highest* foot surface under it
  within ``step_height_max`` of its height, its frame the surface normal with
  the foot's own heading, and its footprint slid inside the polygon by at most
  ``snap_max`` (:func:`~clamber.builtin.transition.snap_inside`);
* a palm is projected along the normal onto the nearest palm surface whose
  plane lies within ``palm_range`` and whose polygon holds the projected point,
  its frame :func:`~clamber.model.geometry.frame_from_normal_up` of the normal.

A plan stored from the same environment and retrieved with Ξ ≈ 0 comes back
unchanged. As for the region adaptation, the first stance is the
environment's start stance and the last must reach the goal.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from clamber.builtin.transition import frames_from_normals_and_headings, snap_inside
from clamber.model.geometry import frame_from_normal_up, rectangle_corners
from clamber.model.robot import RobotModel
from clamber.model.types import FEET, Action, Contact, Environment, Stance

from clamber_library.adaptation import plan_actions
from clamber_library.regions import palm_surface
from clamber_library.sequence import EFFECTORS, ContactSequence

STEP_HEIGHT_MAX = 0.3
"""Largest height change (m) of a foot's vertical projection: the transition model's ``step_height_max``."""
SNAP_MAX = 0.06
"""Largest footprint slide (m) into its surface: the transition model's ``snap_max``."""
PALM_RANGE = 0.1
"""Largest distance (m) from a palm to the plane of the surface it is projected onto."""


def place_feet(positions: np.ndarray, yaws: np.ndarray, feet: Sequence[str], environment: Environment,
               robot: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Feet placed as the transition model places a step, for m points at once.

    Each point is projected along world z onto the highest foot surface within
    :data:`STEP_HEIGHT_MAX` of its height; the frame is the surface normal with
    heading ``yaws[i]``; the footprint of ``feet[i]`` is slid inside the polygon
    by at most :data:`SNAP_MAX`.

    Returns
    -------
    positions (m, 3), frames (m, 3, 3) and surface indices (m,), −1 where no surface is below.
    """
    index = environment.index
    found, heights = index.project_down_batch(positions[:, :2], positions[:, 2], STEP_HEIGHT_MAX)
    frames = np.tile(np.eye(3), (len(positions), 1, 1))
    placed = np.column_stack([positions[:, :2], np.where(found >= 0, heights, positions[:, 2])])
    ok = np.flatnonzero(found >= 0)
    if len(ok):
        frames[ok] = frames_from_normals_and_headings(index.normals[found[ok]], np.cos(yaws[ok]), np.sin(yaws[ok]))
        corners = np.stack([rectangle_corners(robot.end_effectors[foot].size) for foot in FEET])
        which = np.array([FEET.index(feet[i]) for i in ok])
        placed[ok] = snap_inside(index, found[ok], placed[ok], frames[ok], corners, which, SNAP_MAX)
    return placed, frames, found


def _feet(sequence: ContactSequence, rows: np.ndarray, environment: Environment,
          robot: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Positions, frames and surfaces of the foot contacts ``rows``; ``None`` when one has no surface below."""
    heading = sequence.rotations[rows][:, :, 0]
    feet = [EFFECTORS[int(e)] for e in sequence.effectors[rows]]
    placed, frames, found = place_feet(sequence.positions[rows], np.arctan2(heading[:, 1], heading[:, 0]), feet,
                                       environment, robot)
    return None if (found < 0).any() else (placed, frames, found)


def _palm(point: np.ndarray, environment: Environment) -> tuple[np.ndarray, np.ndarray, int] | None:
    """The palm placed on the nearest palm surface within :data:`PALM_RANGE` that holds its projection."""
    best: tuple[float, np.ndarray, np.ndarray, int] | None = None
    for surface in environment.surfaces:
        if not palm_surface(surface):
            continue
        distance = float(surface.signed_distance(point))
        projected = point - distance * surface.normal
        if abs(distance) <= PALM_RANGE and float(surface.inside_margin(projected)) >= 0.0 \
                and (best is None or abs(distance) < best[0]):
            best = (abs(distance), projected, frame_from_normal_up(surface.normal), surface.index)
    return None if best is None else best[1:]


def project_sequence(sequence: ContactSequence, environment: Environment,
                     robot: RobotModel) -> tuple[list[Stance], list[Action]] | None:
    """The retrieved (rigidly moved) sequence's contacts projected onto the environment's surfaces.

    Returns
    -------
    ``(stances, actions)``, or ``None`` when a foot has no surface under it, a palm none in range,
    the first stance holds other end effectors than the start stance, the last stance does not
    reach the goal, or two consecutive stances no longer differ in exactly one end effector.
    """
    start = environment.start
    first = set(sequence.stance_contacts[0])
    if {EFFECTORS[int(sequence.effectors[k])] for k in first} != set(start.end_effectors):
        return None
    rest = np.array([k for k in range(len(sequence)) if k not in first], dtype=int)
    feet = rest[[EFFECTORS[int(sequence.effectors[k])] in FEET for k in rest]] if len(rest) else rest
    contacts: dict[int, Contact] = {k: start[EFFECTORS[int(sequence.effectors[k])]] for k in first}
    if len(feet):
        placed = _feet(sequence, feet, environment, robot)
        if placed is None:
            return None
        for row, position, frame, surface in zip(feet.tolist(), *placed):
            contacts[row] = Contact(EFFECTORS[int(sequence.effectors[row])], position, frame, int(surface))
    for row in rest.tolist():
        if row in contacts:
            continue
        palm = _palm(sequence.positions[row], environment)
        if palm is None:
            return None
        contacts[row] = Contact(EFFECTORS[int(sequence.effectors[row])], palm[0], palm[1], palm[2])
    stances = [Stance({contacts[k].end_effector: contacts[k] for k in indices})
               for indices in sequence.stance_contacts]
    if not environment.reached_goal(stances[-1]):
        return None
    try:
        return stances, plan_actions(stances)
    except ValueError:   # two contacts of one end effector projected onto the same pose
        return None


__all__ = ["PALM_RANGE", "SNAP_MAX", "STEP_HEIGHT_MAX", "place_feet", "project_sequence"]
