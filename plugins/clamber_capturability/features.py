"""Network inputs of Fig. 7.3: frames, mirroring, encoding and the ±2π duplication (§7.6).

Every capture motion starts on one standing foot. The inputs are expressed in
the *standing-foot frame*: origin at the foot, rotated by its yaw about world Z
(roll = pitch = 0, so gravity stays vertical), and mirrored about its x–z plane
when needed so that the *moving* end effector is on the left:

* zero-step and other-foot options: the moving end effector is the other foot,
  so a left standing foot is mirrored;
* palm options: the moving end effector is the palm, so a right palm is
  mirrored (after mirroring a same-side palm stands on a right foot and an
  opposite-side palm on a left foot).

Inputs per query (Fig. 7.3): the standing-foot pose (6: x, y, z and the
Tait–Bryan angles, convention X-Y-Z, in [−π, π)), for one-step options the
capture pose (6), the CoM r₀ (3) and the linear momentum l₀ (3, kg·m/s); k₀ is
assumed zero and is not an input. So 12 inputs for zero-step, 18 otherwise.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from clamber.interfaces.capturability_model import CaptureOption, CaptureQueries
from clamber.model.types import LEFT_FOOT, LEFT_HAND, RIGHT_FOOT, RIGHT_HAND, Contact

#: input dimension of each classifier (Fig. 7.3)
DIMENSIONS = {CaptureOption.ZERO_STEP: 12, CaptureOption.OTHER_FOOT: 18,
              CaptureOption.SAME_SIDE_PALM: 18, CaptureOption.OPPOSITE_SIDE_PALM: 18}
#: columns holding Tait–Bryan angles, per input dimension
ANGLE_COLUMNS = {12: (3, 4, 5), 18: (3, 4, 5, 9, 10, 11)}
#: an angle within this margin (rad) of ±π gets a duplicate shifted by ∓2π in the training data
DUPLICATE_MARGIN = math.radians(30.0)

_MIRROR = np.diag([1.0, -1.0, 1.0])


def capture_option(standing_foot: str, capture_effector: str | None) -> CaptureOption:
    """The Fig. 7.3 option of a capture by ``capture_effector`` (``None``: zero-step) from ``standing_foot``."""
    if capture_effector is None:
        return CaptureOption.ZERO_STEP
    if capture_effector in (LEFT_FOOT, RIGHT_FOOT):
        if capture_effector == standing_foot:
            raise ValueError(f"capture by the standing foot {standing_foot}")
        return CaptureOption.OTHER_FOOT
    moving_side_hand = LEFT_HAND if standing_foot == RIGHT_FOOT else RIGHT_HAND
    return CaptureOption.SAME_SIDE_PALM if capture_effector == moving_side_hand else CaptureOption.OPPOSITE_SIDE_PALM


def mirrored(standing_foot: str, capture_effector: str | None) -> bool:
    """Whether the frame is mirrored so that the moving end effector is on the left."""
    if capture_effector in (LEFT_HAND, RIGHT_HAND):
        return capture_effector == RIGHT_HAND
    return standing_foot == LEFT_FOOT


def foot_frame(foot: Contact, mirror: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(origin, R)`` with ``local = R (world − origin)``: the foot's position and yaw, mirrored if asked."""
    c, s = math.cos(foot.yaw), math.sin(foot.yaw)
    rotation = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])      # Rz(−yaw)
    if mirror:
        rotation = _MIRROR @ rotation
    return np.asarray(foot.position, dtype=float), rotation


def pose_features(contact: Contact, origin: np.ndarray, rotation: np.ndarray, mirror: bool) -> np.ndarray:
    """``(6,)``: the contact's position and X-Y-Z Tait–Bryan angles in the frame (mirrored: S R S)."""
    local = rotation @ np.asarray(contact.rotation, dtype=float)
    if mirror:
        local = local @ _MIRROR          # (S Rz) R S: a proper rotation again
    angles = Rotation.from_matrix(local).as_euler("XYZ")
    return np.concatenate([rotation @ (np.asarray(contact.position, dtype=float) - origin), angles])


def encode_query(standing: Contact, capture: Contact | None, com: np.ndarray, linear_momentum: np.ndarray,
                 ) -> tuple[CaptureOption, np.ndarray]:
    """The option and the Fig. 7.3 input vector of one capture query."""
    option = capture_option(standing.end_effector, None if capture is None else capture.end_effector)
    mirror = mirrored(standing.end_effector, None if capture is None else capture.end_effector)
    origin, rotation = foot_frame(standing, mirror)
    parts = [pose_features(standing, origin, rotation, mirror)]
    if capture is not None:
        parts.append(pose_features(capture, origin, rotation, mirror))
    parts += [rotation @ (np.asarray(com, dtype=float) - origin), rotation @ np.asarray(linear_momentum, dtype=float)]
    return option, np.concatenate(parts)


def standing_foot(stance) -> Contact:  # type: ignore[no-untyped-def]
    """The one standing foot of a Fig. 7.3 capture query; ``ValueError`` otherwise."""
    feet = [c for c in stance if c.end_effector in (LEFT_FOOT, RIGHT_FOOT)]
    if len(feet) != 1 or len(stance.contacts) != 1:
        raise ValueError(f"a Fig. 7.3 capture query stands on exactly one foot, not {list(stance.contacts)}")
    return feet[0]


def encode(queries: CaptureQueries) -> dict[CaptureOption, tuple[np.ndarray, np.ndarray]]:
    """Rows grouped by classifier: ``{option: (query indices, inputs (m, DIMENSIONS[option]))}``.

    The option each row is encoded for is derived from its contacts and must
    equal the query's ``option`` (``ValueError`` otherwise).
    """
    # the pose part of a row depends only on its (standing, capture) contacts: encoded once per pair,
    # the CoM and momentum of all its rows in one matrix product (a planner's batch repeats each pair)
    pairs: dict[tuple[int, int], tuple[CaptureOption, np.ndarray, np.ndarray, np.ndarray, list[int]]] = {}
    options = np.asarray(queries.option).tolist()
    for i, (stance, capture) in enumerate(zip(queries.standing, queries.capture)):
        key = (id(stance), id(capture))
        pair = pairs.get(key)
        if pair is None:
            foot = standing_foot(stance)
            moving = None if capture is None else capture.end_effector
            option = capture_option(foot.end_effector, moving)
            mirror = mirrored(foot.end_effector, moving)
            origin, rotation = foot_frame(foot, mirror)
            poses = [pose_features(foot, origin, rotation, mirror)]
            if capture is not None:
                poses.append(pose_features(capture, origin, rotation, mirror))
            pair = pairs[key] = (option, np.concatenate(poses), origin, rotation, [])
        if pair[0] != options[i]:
            raise ValueError(f"capture query {i}: option {CaptureOption(options[i]).name} but its contacts make "
                             f"{pair[0].name}")
        pair[4].append(i)
    rows: dict[CaptureOption, tuple[list[np.ndarray], list[np.ndarray]]] = {}
    com = np.asarray(queries.com, dtype=float)
    momentum = np.asarray(queries.linear_momentum, dtype=float)
    for option, poses, origin, rotation, members in pairs.values():
        index = np.array(members, dtype=np.int64)
        x = np.hstack([np.repeat(poses[None], len(index), axis=0), (com[index] - origin) @ rotation.T,
                       momentum[index] @ rotation.T])
        ids, xs = rows.setdefault(option, ([], []))
        ids.append(index)
        xs.append(x)
    out = {}
    for option, (ids, xs) in rows.items():
        index = np.concatenate(ids)
        order = np.argsort(index, kind="stable")
        out[option] = (index[order], np.vstack(xs)[order].reshape(len(index), DIMENSIONS[option]))
    return out


def duplicate_wrapped(x: np.ndarray, y: np.ndarray, margin: float = DUPLICATE_MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """Training rows plus, for each row with an angle within ``margin`` of ±π, a copy with those angles ∓2π (§7.6)."""
    columns = list(ANGLE_COLUMNS[x.shape[1]])
    angles = x[:, columns]
    near = np.abs(angles) > math.pi - margin
    rows = np.flatnonzero(near.any(axis=1))
    copies = x[rows].copy()
    shifted = angles[rows] - 2.0 * math.pi * np.sign(angles[rows]) * near[rows]
    copies[:, columns] = shifted
    return np.concatenate([x, copies]), np.concatenate([y, y[rows]])


__all__ = ["ANGLE_COLUMNS", "DIMENSIONS", "DUPLICATE_MARGIN", "capture_option", "duplicate_wrapped", "encode",
           "encode_query", "foot_frame", "mirrored", "pose_features", "standing_foot"]
