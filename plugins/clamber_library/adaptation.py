"""Contacts of a retrieved plan moved into their contact regions: world stances and actions (§4.5.2–4.5.3).

After the rigid alignment of Eqs. 4.5–4.7 every contact of the plan is
projected onto its nearest contact region (Eq. 4.4, Fig. 4.3): its position
to the closest point of the region's disk (on the surface: the disk lies on
it), its orientation rotated by the least rotation that takes its normal onto
the region normal (the rotation about the normal, its yaw on level ground, is
kept). A disk leaves the end effector's radius clear of the surface boundary,
so a projected footprint lies on its surface at any yaw. The start stance is
then the environment's own (the plan's first contacts replaced by it), and the
last stance must reach the goal. The result is what the planner's feasibility
checkers and a :class:`~clamber.interfaces.MotionGenerator` (CES, §4.5.3) take.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from clamber.model.types import Action, ActionType, Contact, Environment, Stance

from clamber_library.regions import ContactRegions
from clamber_library.retrieval import W_R, nearest_regions
from clamber_library.sequence import EFFECTORS, ContactSequence


def align_normals(rotations: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Each frame (n×3×3) turned by the least rotation taking its z axis onto ``normals[i]`` (Rodrigues)."""
    z = rotations[:, :, 2]
    axis = np.cross(z, normals)
    sine = np.linalg.norm(axis, axis=1)
    cosine = np.einsum("nd,nd->n", z, normals)
    unit = axis / np.where(sine > 1e-12, sine, 1.0)[:, None]
    skew = np.zeros((len(z), 3, 3))
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -unit[:, 2], unit[:, 1], -unit[:, 0]
    skew -= skew.transpose(0, 2, 1)
    turn = np.eye(3)[None] + sine[:, None, None] * skew + (1.0 - cosine)[:, None, None] * (skew @ skew)
    opposite = (sine <= 1e-12) & (cosine < 0.0)
    if opposite.any():   # a half turn about the frame's own x axis
        x = rotations[opposite, :, 0]
        turn[opposite] = 2.0 * x[:, :, None] * x[:, None, :] - np.eye(3)[None]
    return turn @ rotations


def project_contacts(sequence: ContactSequence, regions: ContactRegions,
                     w_r: float = W_R) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Positions, rotations and surface indices of every contact projected onto its nearest region (Fig. 4.3).

    ``None`` when a contact has no region in range (Eq. 4.4 within the attraction range).
    """
    nearest, _ = nearest_regions(sequence.positions, sequence.rotations[:, :, 2], sequence.effectors, regions, w_r)
    if np.any(nearest < 0):
        return None
    centres, radii = regions.centres[nearest], regions.radii[nearest]
    normals = regions.rotations[nearest, :, 2]
    offset = sequence.positions - centres
    planar = offset - np.einsum("nd,nd->n", offset, normals)[:, None] * normals
    rho = np.linalg.norm(planar, axis=1)
    scale = np.where(rho <= radii, 1.0, radii / np.where(rho > 0.0, rho, 1.0))
    positions = centres + planar * scale[:, None]
    return positions, align_normals(sequence.rotations, normals), regions.surfaces[nearest]


def plan_actions(stances: Sequence[Stance]) -> list[Action]:
    """The action leading from each stance to the next: the one end effector moved, added or broken.

    Raises
    ------
    ValueError
        Two consecutive stances that do not differ in exactly one end effector.
    """
    actions = []
    for number, (before, after) in enumerate(zip(stances, stances[1:])):
        changed = [ee for ee in EFFECTORS if (ee in before) != (ee in after) or
                   (ee in before and before[ee].identity != after[ee].identity)]
        if len(changed) != 1:
            raise ValueError(f"stances {number} and {number + 1} differ in {changed}, not in one end effector")
        ee = changed[0]
        kind = ActionType.MOVE if ee in before and ee in after else ActionType.ADD if ee in after else \
            ActionType.BREAK
        actions.append(Action(ee, kind))
    return actions


def adapt(retrieved_sequence: ContactSequence, regions: ContactRegions,
          environment: Environment) -> tuple[list[Stance], list[Action]] | None:
    """The retrieved plan's world stances and actions, its contacts moved into their regions.

    ``retrieved_sequence`` is the stored plan's aligned sequence moved by its
    retrieval transform (:func:`clamber_library.sequence.transform_sequence`).
    The first stance is ``environment.start`` exactly (its contacts replace
    the plan's first ones, so it must hold the same end effectors).

    Returns
    -------
    ``(stances, actions)``, or ``None`` when a contact has no region in range,
    the first stance holds other end effectors than the start stance, the
    last stance does not reach the goal, or a step lands (to 1 mm) on the
    contact it left.
    """
    projected = project_contacts(retrieved_sequence, regions)
    if projected is None:
        return None
    positions, rotations, surfaces = projected
    contacts = [Contact(EFFECTORS[int(e)], positions[k], rotations[k], int(surfaces[k]))
                for k, e in enumerate(retrieved_sequence.effectors)]
    first = retrieved_sequence.stance_contacts[0]
    start = environment.start
    if {contacts[k].end_effector for k in first} != set(start.end_effectors):
        return None
    for k in first:
        contacts[k] = start[contacts[k].end_effector]
    stances = [Stance({contacts[k].end_effector: contacts[k] for k in indices})
               for indices in retrieved_sequence.stance_contacts]
    if not environment.reached_goal(stances[-1]):
        return None
    if any(before.key() == after.key() for before, after in zip(stances, stances[1:])):
        return None   # a step projected onto the contact it left: no transition is left
    return stances, plan_actions(stances)


__all__ = ["adapt", "align_normals", "plan_actions", "project_contacts"]
