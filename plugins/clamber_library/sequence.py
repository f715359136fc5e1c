"""A plan's aligned contact sequence (Eq. 4.1, §4.4.1): what the library stores, compares and moves.

The contact set C(π) = {⟨c_k = (X_k, Q_k), e_k⟩} of Eq. 4.1 is kept in plan
order, the released code's convention (CHAPTERS.md §A): the initial stance's
contacts (both feet, and the palms already in contact), then every contact
made afterwards, in order; a contact is one entry for as long as it is held.

Alignment (§4.4.1): the start and goal points are the mean foot positions of
the first and last stance; the aligned frame has its origin at the start point
and is yawed about world z so that the goal point lies on its +x axis. Two
plans that differ by a rigid motion (x, y, z, yaw) have the same aligned
sequence. A plan whose start and goal points coincide in xy takes the initial
stance's heading as its x axis instead (still covariant under rigid motions).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from clamber.model.types import END_EFFECTORS, LEFT_FOOT, RIGHT_FOOT, Contact, Stance

EFFECTORS: tuple[str, ...] = END_EFFECTORS
"""End effectors of a sequence; a contact's effector code is its index here."""

LENGTH_EPSILON = 1e-6
"""Start–goal xy distance (m) below which the initial heading fixes the aligned x axis."""


@dataclass(frozen=True, eq=False)
class ContactSequence:
    """The contacts of one plan in order (Eq. 4.1), in one frame.

    Attributes
    ----------
    positions
        ``X_k`` (n×3, m).
    rotations
        ``R_frame_contact`` (n×3×3); :attr:`quaternions` is derived from them.
    effectors
        ``e_k`` (n,), indices into :data:`EFFECTORS`.
    stance_contacts
        For every stance of the plan, the indices of its contacts (in
        :data:`EFFECTORS` order).
    start_feet, goal_feet
        Indices of the (left, right) foot contacts of the first and last stance.
    length
        The start–goal xy distance (m) of the mean foot positions.
    surfaces
        The surface index each contact lay on when the plan was made (−1 when
        unknown: a retrieved plan's surfaces are the adaptation's business).
    """

    positions: np.ndarray
    rotations: np.ndarray
    effectors: np.ndarray
    stance_contacts: tuple[tuple[int, ...], ...]
    start_feet: tuple[int, int]
    goal_feet: tuple[int, int]
    length: float
    surfaces: np.ndarray

    @cached_property
    def quaternions(self) -> np.ndarray:
        """``Q_k`` (n×4, ``[x, y, z, w]``, ``w ≥ 0``) of the rotations, computed once."""
        quaternions = Rotation.from_matrix(self.rotations).as_quat() if len(self.rotations) else np.zeros((0, 4))
        return np.where(quaternions[:, 3:4] < 0, -quaternions, quaternions)

    def __len__(self) -> int:
        return len(self.positions)

    @property
    def start_point(self) -> np.ndarray:
        """Mean position of the first stance's feet (m)."""
        return self.positions[list(self.start_feet)].mean(axis=0)

    @property
    def goal_point(self) -> np.ndarray:
        """Mean position of the last stance's feet (m)."""
        return self.positions[list(self.goal_feet)].mean(axis=0)


def yaw_transform(x: float, y: float, z: float, theta: float) -> np.ndarray:
    """The 4×4 homogeneous transform of a 4-DOF rigid motion: rotate by ``theta`` about z, then translate."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]])


def _apply(seq: ContactSequence, transform: np.ndarray) -> ContactSequence:
    rotation, translation = transform[:3, :3], transform[:3, 3]
    return ContactSequence(seq.positions @ rotation.T + translation, np.einsum("ij,njk->nik", rotation, seq.rotations),
                           seq.effectors, seq.stance_contacts, seq.start_feet, seq.goal_feet, seq.length,
                           seq.surfaces)


def transform_sequence(seq: ContactSequence, x: float, y: float, z: float, theta: float) -> ContactSequence:
    """``seq`` moved by the rigid 4-DOF motion ``(x, y, z, θ)`` (the plan-as-a-rigid-body of Eq. 4.5)."""
    return _apply(seq, yaw_transform(x, y, z, theta))


def world_sequence(stances: Sequence[Stance]) -> ContactSequence:
    """The contact sequence of a plan's stances, in the world frame (not aligned).

    Raises
    ------
    ValueError
        No stances, a stance without both feet, or an unknown end effector.
    """
    if not stances:
        raise ValueError("a plan without stances has no contact sequence")
    contacts: list[Contact] = []
    held: dict[str, tuple[tuple[int, ...], int]] = {}
    stance_contacts = []
    for number, stance in enumerate(stances):
        if LEFT_FOOT not in stance or RIGHT_FOOT not in stance:
            raise ValueError(f"stances[{number}] does not hold both feet")
        indices = []
        current: dict[str, tuple[tuple[int, ...], int]] = {}
        for contact in stance:
            if contact.end_effector not in EFFECTORS:
                raise ValueError(f"stances[{number}]: unknown end effector {contact.end_effector!r}")
            previous = held.get(contact.end_effector)
            if previous is not None and previous[0] == contact.identity:
                index = previous[1]
            else:
                index = len(contacts)
                contacts.append(contact)
            current[contact.end_effector] = (contact.identity, index)
            indices.append(index)
        held = current
        stance_contacts.append(tuple(indices))
    effectors = np.array([EFFECTORS.index(c.end_effector) for c in contacts], dtype=np.int64)
    first, last = stances[0], stances[-1]
    start_feet = (_held_index(stance_contacts[0], first, LEFT_FOOT), _held_index(stance_contacts[0], first, RIGHT_FOOT))
    goal_feet = (_held_index(stance_contacts[-1], last, LEFT_FOOT), _held_index(stance_contacts[-1], last, RIGHT_FOOT))
    positions = np.array([c.position for c in contacts], dtype=float)
    rotations = np.array([c.rotation for c in contacts], dtype=float)
    delta = (positions[list(goal_feet)].mean(axis=0) - positions[list(start_feet)].mean(axis=0))[:2]
    return ContactSequence(positions, rotations, effectors, tuple(stance_contacts), start_feet, goal_feet,
                           float(np.hypot(*delta)), np.array([c.surface for c in contacts], dtype=np.int64))


def _held_index(indices: tuple[int, ...], stance: Stance, end_effector: str) -> int:
    """The sequence index of ``end_effector``'s contact in a stance whose contacts are ``indices``."""
    return indices[stance.end_effectors.index(end_effector)]


def alignment_transform(seq: ContactSequence) -> np.ndarray:
    """``T_world_aligned`` (4×4) of a world-frame sequence (§4.4.1)."""
    start, goal = seq.start_point, seq.goal_point
    delta = goal[:2] - start[:2]
    if np.hypot(*delta) > LENGTH_EPSILON:
        theta = math.atan2(delta[1], delta[0])
    else:
        yaws = [math.atan2(seq.rotations[i][1, 0], seq.rotations[i][0, 0]) for i in seq.start_feet]
        theta = math.atan2(sum(map(math.sin, yaws)), sum(map(math.cos, yaws)))
    return yaw_transform(float(start[0]), float(start[1]), float(start[2]), theta)


def align(world: ContactSequence) -> tuple[ContactSequence, np.ndarray]:
    """A world-frame sequence in its aligned frame (§4.4.1), and ``T_world_aligned`` (4×4)."""
    transform = alignment_transform(world)
    return _apply(world, np.linalg.inv(transform)), transform


def aligned_sequence(stances: Sequence[Stance]) -> tuple[ContactSequence, np.ndarray]:
    """The plan's contact sequence in its aligned frame (§4.4.1) and ``T_world_aligned`` (4×4).

    ``stances_from_sequence(seq, T_world_aligned)`` gives the stances back.
    """
    return align(world_sequence(stances))


def stance_documents(seq: ContactSequence) -> list[dict[str, Any]]:
    """The SPEC §2 ``stances`` entries of a sequence's stances (as :func:`clamber.formats.plan.stance_document`
    writes them), from its arrays: one batched quaternion conversion instead of one per contact."""
    contacts = [{"position": p, "quaternion": q, "surface": int(s)}
                for p, q, s in zip(seq.positions.tolist(), seq.quaternions.tolist(), seq.surfaces)]
    return [{"contacts": {EFFECTORS[int(seq.effectors[k])]: contacts[k] for k in indices}}
            for indices in seq.stance_contacts]


def stances_from_sequence(seq: ContactSequence, transform: np.ndarray | None = None,
                          surfaces: Sequence[int] | None = None) -> list[Stance]:
    """The stances of ``seq``, moved by the 4×4 ``transform`` (e.g. ``T_world_aligned``) when given.

    Each contact keeps ``surfaces[k]`` (default: the sequence's own
    ``surfaces``; −1 where the adaptation assigns the surface).
    """
    moved = seq if transform is None else _apply(seq, np.asarray(transform, dtype=float))
    surface_of = moved.surfaces if surfaces is None else np.asarray(surfaces, dtype=np.int64)
    contacts = [Contact(EFFECTORS[int(e)], moved.positions[k].copy(), moved.rotations[k].copy(), int(surface_of[k]))
                for k, e in enumerate(moved.effectors)]
    return [Stance({contacts[k].end_effector: contacts[k] for k in indices}) for indices in moved.stance_contacts]


__all__ = ["EFFECTORS", "ContactSequence", "align", "aligned_sequence", "alignment_transform", "stance_documents",
           "stances_from_sequence",
           "transform_sequence", "world_sequence", "yaw_transform"]
