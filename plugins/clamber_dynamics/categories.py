"""The 10 contact-transition categories of Fig. 6.4 and the network input/output encodings (§6.6).

Categories (1-based, as Fig. 6.4; the moving end effector is on the left
after mirroring):

====  ========================  ===========================  ====
 #    initial contacts          transition                   dim
====  ========================  ===========================  ====
 1    feet                      move a foot                   24
 2    feet                      add a palm                    24
 3    feet + one palm           move the inner foot           30
 4    feet + one palm           move the outer foot           30
 5    feet + one palm           break the palm                24
 6    feet + one palm           move the palm                 30
 7    feet + one palm           add the other palm            30
 8    feet + both palms         move a foot                   36
 9    feet + both palms         move a palm                   36
 10   feet + both palms         break a palm                  30
====  ========================  ===========================  ====

Encoding (as the original planner does, UM-ARM-Lab/escher_openrave_cpp,
``ContactState::getStandardInputState``): everything is expressed in the
*reference frame* of the parent stance — the feet mid-point with the mean
feet heading, no roll or pitch. When the moving end effector is on the right
the whole transition is mirrored (``y → −y`` in the reference frame, left ↔
right), so the networks only learn left-side moves. The input is the poses of
the parent's left foot, right foot, left palm, right palm (those in contact),
then the new pose (move/add), each as ``x, y, z, roll, pitch, yaw``
(Tait–Bryan Z-Y-X, angles in [−π, π)), then the initial CoM position and
velocity. Palm frames (z = wall normal, x up the wall) would sit at pitch
−90°, a Tait–Bryan singularity, so a palm is encoded by its frame turned
about its y axis (x = into the wall, z = up the wall): a vertical wall then
has roll = pitch = 0 and its orientation in yaw.

Outputs (regressor): objective, final CoM (3), final CoM velocity (3), in
the same (mirrored) reference frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from clamber.model.types import FEET, HANDS, LEFT_FOOT, LEFT_HAND, RIGHT_FOOT, RIGHT_HAND, ActionType, Stance

CATEGORIES = tuple(range(1, 11))
DIMENSIONS = {1: 24, 2: 24, 3: 30, 4: 30, 5: 24, 6: 30, 7: 30, 8: 36, 9: 36, 10: 30}
DESCRIPTIONS = {
    1: "feet only: move a foot", 2: "feet only: add a palm", 3: "feet + palm: move the inner foot",
    4: "feet + palm: move the outer foot", 5: "feet + palm: break the palm", 6: "feet + palm: move the palm",
    7: "feet + palm: add the other palm", 8: "feet + both palms: move a foot",
    9: "feet + both palms: move a palm", 10: "feet + both palms: break a palm",
}
OUTPUTS = ("objective", "com_x", "com_y", "com_z", "com_vx", "com_vy", "com_vz")
#: palm frame → encoding frame (x_enc = −z_palm, y_enc = y_palm, z_enc = x_palm)
PALM_ENCODING = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
_SWAP = {LEFT_FOOT: RIGHT_FOOT, RIGHT_FOOT: LEFT_FOOT, LEFT_HAND: RIGHT_HAND, RIGHT_HAND: LEFT_HAND}


def category_of(parent: Stance, end_effector: str, kind: ActionType) -> int:
    """Fig. 6.4 category (1–10) of moving/adding/breaking ``end_effector`` from ``parent``."""
    palms = [h for h in HANDS if h in parent]
    foot = end_effector in FEET
    if not palms:
        return 1 if foot else 2
    if len(palms) == 1:
        if foot:
            same_side = (end_effector == LEFT_FOOT) == (palms[0] == LEFT_HAND)
            return 3 if same_side else 4
        if kind is ActionType.BREAK:
            return 5
        return 6 if end_effector in parent else 7
    if foot:
        return 8
    return 10 if kind is ActionType.BREAK else 9


def is_mirrored(end_effector: str) -> bool:
    """Right-side moves are mirrored onto the left."""
    return end_effector in (RIGHT_FOOT, RIGHT_HAND)


@dataclass(frozen=True)
class Frame:
    """The reference frame of a parent stance: origin (m), yaw (rad), and whether the transition is mirrored."""

    origin: np.ndarray
    yaw: float
    mirrored: bool

    @cached_property
    def rotation(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def point_in(self, p: np.ndarray) -> np.ndarray:
        """World points (…×3) → (mirrored) reference frame."""
        local = (np.asarray(p, dtype=float) - self.origin) @ self.rotation
        return local * np.array([1.0, -1.0, 1.0]) if self.mirrored else local

    def vector_in(self, v: np.ndarray) -> np.ndarray:
        local = np.asarray(v, dtype=float) @ self.rotation
        return local * np.array([1.0, -1.0, 1.0]) if self.mirrored else local

    def point_out(self, p: np.ndarray) -> np.ndarray:
        """(Mirrored) reference-frame points (…×3) → world."""
        p = np.asarray(p, dtype=float)
        p = p * np.array([1.0, -1.0, 1.0]) if self.mirrored else p
        return p @ self.rotation.T + self.origin

    def vector_out(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        v = v * np.array([1.0, -1.0, 1.0]) if self.mirrored else v
        return v @ self.rotation.T


def reference_frame(parent: Stance, end_effector: str) -> Frame:
    """The parent's feet mean frame (mean position, mean heading), mirrored for right-side moves."""
    return Frame(parent.feet_midpoint.copy(), parent.heading, is_mirrored(end_effector))


def tait_bryan(rotation: np.ndarray) -> np.ndarray:
    """``roll, pitch, yaw`` (rad, in [−π, π)) with ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (gimbal lock: all in yaw)."""
    return tait_bryan_batch(rotation)[0]


def wrap(angles: np.ndarray) -> np.ndarray:
    """Angles into [−π, π)."""
    return (np.asarray(angles) + math.pi) % (2.0 * math.pi) - math.pi


def encode(parent: Stance, child: Stance, end_effector: str, kind: ActionType, com: np.ndarray,
           com_velocity: np.ndarray) -> tuple[int, np.ndarray, Frame]:
    """Category, input vector (Fig. 6.4 dimension) and reference frame of one transition.

    The one-move case of :func:`encode_batch`, so data generation and the
    planner share a single encoding.
    """
    new = [] if kind is ActionType.BREAK else [child[end_effector]]
    batch = encode_batch(parent, [(end_effector, kind)], [c.position for c in new], [c.rotation for c in new],
                         com, com_velocity)
    category = int(batch.categories[0])
    return category, batch.inputs[0, :DIMENSIONS[category]].copy(), reference_frame(parent, end_effector)


def tait_bryan_batch(rotation: np.ndarray) -> np.ndarray:
    """:func:`tait_bryan` of n×3×3 rotations (n×3)."""
    r = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
    angles = np.empty((len(r), 3))
    np.arctan2(r[:, 2, 1], r[:, 2, 2], out=angles[:, 0])
    np.arcsin(np.minimum(np.maximum(-r[:, 2, 0], -1.0), 1.0), out=angles[:, 1])
    np.arctan2(r[:, 1, 0], r[:, 0, 0], out=angles[:, 2])
    locked = np.abs(r[:, 2, 0]) >= 1.0 - 1e-9
    if locked.any():  # gimbal lock: put everything in yaw
        angles[locked, 0] = 0.0
        angles[locked, 2] = np.arctan2(-r[locked, 0, 1], r[locked, 1, 1])
    return wrap(angles)


#: element-wise form of ``M @ local @ M``, ``M = diag(1, −1, 1)`` (exact sign flips), by mirrored flag
_MIRROR_SIGNS = np.array([np.ones((3, 3)), np.outer([1.0, -1.0, 1.0], [1.0, -1.0, 1.0])])
#: per mirrored flag, the factors of ``[1, −1, 1]`` applied to reference-frame points and vectors
_AXIS_SIGNS = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, 1.0]])
#: the same for the CoM position and velocity (the last 6 inputs)
_TAIL_SIGNS = np.tile(_AXIS_SIGNS, 2)
_CANONICAL = (LEFT_FOOT, RIGHT_FOOT, LEFT_HAND, RIGHT_HAND)


@dataclass(frozen=True)
class EncodedBatch:
    """The network inputs of many transitions out of one parent stance (:func:`encode_batch`).

    Attributes
    ----------
    categories : numpy.ndarray
        (n,) Fig. 6.4 category of each transition.
    mirrored : numpy.ndarray
        (n,) whether the transition is mirrored (a right-side move).
    inputs : numpy.ndarray
        (n, w) inputs, zero padded: row ``i``'s input vector is
        ``inputs[i, :DIMENSIONS[categories[i]]]``.
    frame : Frame
        The parent's reference frame, unmirrored (mirrored rows use its mirror image).
    present : tuple of int
        The categories that occur, ascending.
    """

    categories: np.ndarray
    mirrored: np.ndarray
    inputs: np.ndarray
    frame: Frame
    present: tuple[int, ...]

    def com_out(self, outputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n×6) final CoM positions and velocities (outputs 1–6), row ``i`` in transition ``i``'s
        (mirrored) reference frame → world (:meth:`Frame.point_out`, :meth:`Frame.vector_out`).

        Both in one product: the mirror as a sign per row and column, then the
        yaw rotation of the frame, on the (2n×3) stack of the two.
        """
        n = len(outputs)
        signs = _TAIL_SIGNS[self.mirrored.view(np.int8)]
        world = ((outputs * signs).reshape(2 * n, 3) @ self.frame.rotation.T).reshape(n, 6)
        return world[:, :3] + self.frame.origin, world[:, 3:]


def encode_batch(parent: Stance, moves: Sequence[tuple[str, ActionType]], positions: Sequence[np.ndarray],
                 rotations: Sequence[np.ndarray], com: np.ndarray, com_velocity: np.ndarray) -> EncodedBatch:
    """The network inputs (module docstring) of many transitions out of one parent, vectorised.

    Parameters
    ----------
    parent
        The stance every transition starts from.
    moves
        Per transition, ``(end_effector, kind)``.
    positions, rotations
        The new contact (3-vectors, 3×3 matrices) of each move that is not a
        ``break``, in the order of ``moves``.
    com, com_velocity
        The parent's CoM position and velocity (world).

    Returns
    -------
    EncodedBatch
        Row ``i`` is transition ``i``'s category and input vector. The
        mirror ``y → −y`` and ``PALM_ENCODING`` are applied as the exact sign
        flips and column permutations they are; the poses of the parent's
        contacts are encoded once per side (mirrored or not), all poses in one
        pass, the CoM once per side, and the category once per distinct move.

    Raises
    ------
    AssertionError
        A move whose input does not have its category's dimension.
    """
    n = len(moves)
    index: dict[tuple[str, ActionType], int] = {}
    codes = [index.setdefault(move, len(index)) for move in moves]
    p = sum(ee in parent for ee in _CANONICAL)
    table = []                    # per distinct move: category, mirrored, places a contact, is a palm
    for ee, kind in index:
        category = category_of(parent, ee, kind)
        has_new = kind is not ActionType.BREAK
        if 6 * p + 6 * (1 + has_new) != DIMENSIONS[category]:
            raise AssertionError(f"category {category}: {6 * p + 6 * (1 + has_new)} inputs, "
                                 f"expected {DIMENSIONS[category]}")
        table.append((category, is_mirrored(ee), has_new, ee in HANDS))
    info = np.array(table, dtype=np.int64).reshape(-1, 4)[np.array(codes, dtype=np.intp)]
    categories = info[:, 0]
    side = info[:, 1].astype(np.int8)            # 1: mirrored
    has_new = info[:, 2].astype(bool)
    m = len(positions)
    if m != np.count_nonzero(has_new):
        raise ValueError(f"{m} new contacts for {np.count_nonzero(has_new)} moves that place one")
    frame = Frame(parent.feet_midpoint.copy(), parent.heading, False)
    # poses to encode: the parent's contacts as seen from each side (canonical end effector `c`
    # shows the pose of `c`, or of its mirror image `swap(c)`), then the new contacts
    seen = [parent[ee] for ee in _CANONICAL if ee in parent]
    seen += [parent[_SWAP[ee]] for ee in _CANONICAL if _SWAP[ee] in parent]
    all_positions = np.concatenate([*(contact.position for contact in seen), *positions]).reshape(2 * p + m, 3)
    all_rotations = np.concatenate([*(contact.rotation for contact in seen), *rotations]).reshape(2 * p + m, 3, 3)
    pose_side = np.empty(2 * p + m, dtype=np.int8)
    pose_side[:p] = 0
    pose_side[p:2 * p] = 1
    pose_side[2 * p:] = side if m == n else side[has_new]
    palm = np.empty(2 * p + m, dtype=bool)
    palm[:2 * p] = [contact.end_effector in HANDS for contact in seen]
    palm[2 * p:] = info[:, 3] if m == n else info[has_new, 3]
    # into the (mirrored) reference frame, then PALM_ENCODING and tait_bryan, on every row
    poses = np.empty((2 * p + m, 6))
    np.multiply(np.dot(all_positions - frame.origin, frame.rotation), _AXIS_SIGNS[pose_side], out=poses[:, :3])
    local = np.matmul(frame.rotation.T, all_rotations)
    local *= _MIRROR_SIGNS[pose_side]
    if palm.any():
        local[palm] = local[palm] @ PALM_ENCODING
    poses[:, 3:] = tait_bryan_batch(local)
    prefix = poses[:2 * p].reshape(2, 6 * p)
    tail = np.empty(6)
    tail[:3] = (np.asarray(com, dtype=float) - frame.origin) @ frame.rotation
    tail[3:] = np.asarray(com_velocity, dtype=float) @ frame.rotation
    tail = tail * _TAIL_SIGNS
    if m == n:
        inputs = np.concatenate([prefix[side], poses[2 * p:], tail[side]], axis=1)
    else:
        inputs = np.zeros((n, 6 * p + 12))
        inputs[:, :6 * p] = prefix[side]
        inputs[has_new, 6 * p:6 * p + 6] = poses[2 * p:]
        inputs[has_new, 6 * p + 6:] = tail[side[has_new]]
        inputs[~has_new, 6 * p:6 * p + 6] = tail[side[~has_new]]
    present = tuple(sorted({row[0] for row in table}))
    return EncodedBatch(categories, side.view(bool), inputs, frame, present)


def encode_outputs(frame: Frame, objective: float, final_com: np.ndarray, final_velocity: np.ndarray) -> np.ndarray:
    """The 7 regression targets in the reference frame."""
    return np.concatenate([[objective], frame.point_in(final_com), frame.vector_in(final_velocity)])


def decode_outputs(frame: Frame, outputs: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Objective, world final CoM and velocity from the 7 outputs."""
    outputs = np.asarray(outputs, dtype=float)
    return float(outputs[0]), frame.point_out(outputs[1:4]), frame.vector_out(outputs[4:7])


def angle_columns(category: int) -> np.ndarray:
    """Indices of the angle features of a category's input (3 per pose)."""
    poses = (DIMENSIONS[category] - 6) // 6
    return np.array([6 * p + k for p in range(poses) for k in (3, 4, 5)])


def duplicate_near_pi(x: np.ndarray, category: int, margin: float = math.pi / 4) -> np.ndarray:
    """The ±2π trick of §6.6: per angle within ``margin`` of ±π, a copy of the sample with it shifted by ∓2π.

    Returns the indices into ``x`` of the rows to copy and the shifted copies, stacked
    as ``(rows, copies)``; train on ``concat(x, copies)`` with labels ``labels[rows]``.
    """
    rows, copies = [], []
    for col in angle_columns(category):
        near = np.nonzero(np.abs(x[:, col]) > math.pi - margin)[0]
        if len(near):
            shifted = x[near].copy()
            shifted[:, col] -= 2.0 * math.pi * np.sign(shifted[:, col])
            rows.append(near)
            copies.append(shifted)
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros((0, x.shape[1]))
    return np.concatenate(rows), np.vstack(copies)
