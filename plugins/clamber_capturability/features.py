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
from dataclasses import dataclass
from typing import Sequence

import numpy as np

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


def foot_frames(yaw: np.ndarray, mirror: np.ndarray) -> np.ndarray:
    """``(n, 3, 3)`` rotations ``R`` with ``local = R (world − foot)``: Rz(−yaw), then S = diag(1, −1, 1)
    where mirrored."""
    c, s = np.cos(yaw), np.sin(yaw)
    sign = np.where(mirror, -1.0, 1.0)
    out = np.zeros((len(yaw), 3, 3))
    out[:, 0, 0], out[:, 0, 1] = c, s
    out[:, 1, 0], out[:, 1, 1] = -s * sign, c * sign
    out[:, 2, 2] = 1.0
    return out


def tait_bryan_xyz(rotation: np.ndarray) -> np.ndarray:
    """``(n, 3)`` intrinsic X-Y-Z angles of ``(n, 3, 3)`` rotations, ``R = Rx(a) Ry(b) Rz(c)``, in [−π, π]."""
    a = np.arctan2(-rotation[:, 1, 2], rotation[:, 2, 2])
    b = np.arcsin(np.clip(rotation[:, 0, 2], -1.0, 1.0))
    c = np.arctan2(-rotation[:, 0, 1], rotation[:, 0, 0])
    return np.column_stack([a, b, c])


def pose_features(position: np.ndarray, rotation: np.ndarray, origin: np.ndarray, frame: np.ndarray,
                  mirror: np.ndarray) -> np.ndarray:
    """``(n, 6)``: contact positions and X-Y-Z Tait–Bryan angles in the frames (mirrored: S Rz R S)."""
    local = frame @ rotation
    local[mirror] = local[mirror] @ _MIRROR          # S Rz R S: a proper rotation again
    return np.concatenate([np.einsum("nij,nj->ni", frame, position - origin), tait_bryan_xyz(local)], axis=1)


def encode_rows(standing: list[Contact], capture: list[Contact | None], com: np.ndarray,
                linear_momentum: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Options ``(n,)`` and inputs ``(n, 18)`` (zero-step rows use their first 12 columns, the rest 0)."""
    n = len(standing)
    names = [None if c is None else c.end_effector for c in capture]
    options = np.array([int(capture_option(f.end_effector, e)) for f, e in zip(standing, names)], dtype=np.int64)
    mirror = np.array([mirrored(f.end_effector, e) for f, e in zip(standing, names)], dtype=bool)
    origin = np.array([f.position for f in standing], dtype=float).reshape(n, 3)
    frame = foot_frames(np.array([f.yaw for f in standing], dtype=float), mirror)
    rotation = np.array([f.rotation for f in standing], dtype=float).reshape(n, 3, 3)
    x = np.zeros((n, 18))
    x[:, :6] = pose_features(origin, rotation, origin, frame, mirror)
    one = np.flatnonzero(options != CaptureOption.ZERO_STEP)
    zero = np.flatnonzero(options == CaptureOption.ZERO_STEP)
    state = np.concatenate([np.einsum("nij,nj->ni", frame, np.asarray(com, dtype=float).reshape(n, 3) - origin),
                            np.einsum("nij,nj->ni", frame, np.asarray(linear_momentum, dtype=float).reshape(n, 3))],
                           axis=1)
    if len(one):
        moved = [capture[i] for i in one]
        x[one, 6:12] = pose_features(np.array([c.position for c in moved], dtype=float).reshape(-1, 3),
                                     np.array([c.rotation for c in moved], dtype=float).reshape(-1, 3, 3),
                                     origin[one], frame[one], mirror[one])
        x[one, 12:] = state[one]
    x[zero, 6:12] = state[zero]
    return options, x


def encode_query(standing: Contact, capture: Contact | None, com: np.ndarray, linear_momentum: np.ndarray,
                 ) -> tuple[CaptureOption, np.ndarray]:
    """The option and the Fig. 7.3 input vector of one capture query."""
    options, x = encode_rows([standing], [capture], np.asarray(com)[None], np.asarray(linear_momentum)[None])
    option = CaptureOption(int(options[0]))
    return option, x[0, :DIMENSIONS[option]]


def standing_foot(stance) -> Contact:  # type: ignore[no-untyped-def]
    """The one standing foot of a Fig. 7.3 capture query; ``ValueError`` otherwise."""
    contacts = stance.contacts
    if len(contacts) != 1:
        raise ValueError(f"a Fig. 7.3 capture query stands on exactly one foot, not {list(contacts)}")
    (foot,) = contacts.values()
    if foot.end_effector not in (LEFT_FOOT, RIGHT_FOOT):
        raise ValueError(f"a Fig. 7.3 capture query stands on one foot, not on {foot.end_effector}")
    return foot


def encode(queries: CaptureQueries) -> dict[CaptureOption, tuple[np.ndarray, np.ndarray]]:
    """Rows grouped by classifier: ``{option: (query indices, inputs (m, DIMENSIONS[option]))}``.

    The whole batch is encoded at once (NumPy); the option each row is encoded
    for is derived from its contacts and must equal the query's ``option``
    (``ValueError`` otherwise).
    """
    given = np.asarray(queries.option, dtype=np.int64)
    if not len(given):
        return {}
    options, x = encode_rows([standing_foot(s) for s in queries.standing], list(queries.capture), queries.com,
                             queries.linear_momentum)
    wrong = np.flatnonzero(options != given)
    if len(wrong):
        i = int(wrong[0])
        raise ValueError(f"capture query {i}: option {CaptureOption(int(given[i])).name} but its contacts make "
                         f"{CaptureOption(int(options[i])).name}")
    return by_option(options, x)


def by_option(options: np.ndarray, x: np.ndarray) -> dict[CaptureOption, tuple[np.ndarray, np.ndarray]]:
    """Per capture option present in ``options``: its row indices and their inputs, cut to the option's
    Fig. 7.3 dimension (rows of ``x`` are padded to the widest option)."""
    out = {}
    for option in CaptureOption:
        rows = np.flatnonzero(options == option)
        if len(rows):
            out[option] = (rows, x[rows, :DIMENSIONS[option]])
    return out


@dataclass(frozen=True)
class OptionTable:
    """The contact part of the Fig. 7.3 inputs of capture options, encoded once (rows of one or more
    standing feet); :func:`encode_states` adds the state columns of any CoM and momentum.

    Attributes
    ----------
    option
        ``(m,)`` :class:`CaptureOption` of each row.
    contact
        ``(m, 12)``: the standing-foot pose (6) and the capture pose (6; unused by zero-step rows) in
        the frame.
    origin, frame
        ``(m, 3)`` standing-foot position and ``(m, 3, 3)`` frame rotation (mirrored where the row is).
    """

    option: np.ndarray
    contact: np.ndarray
    origin: np.ndarray
    frame: np.ndarray

    def __len__(self) -> int:
        return len(self.option)

    @classmethod
    def of(cls, standing: Contact, capture: Sequence[Contact | None]) -> "OptionTable":
        """The rows of ``capture`` (``None``: zero-step) from one standing foot, as :func:`encode_rows`
        encodes them."""
        m = len(capture)
        options, x = encode_rows([standing] * m, list(capture), np.zeros((m, 3)), np.zeros((m, 3)))
        mirror = np.array([mirrored(standing.end_effector, None if c is None else c.end_effector)
                           for c in capture], dtype=bool)
        return cls(options, x[:, :12].copy(), np.repeat(np.asarray(standing.position, dtype=float)[None], m, axis=0),
                   foot_frames(np.full(m, float(standing.yaw)), mirror))

    @classmethod
    def concatenate(cls, tables: Sequence["OptionTable"]) -> "OptionTable":
        """One table of the rows of ``tables`` in order."""
        return cls(*(np.concatenate([getattr(t, f) for t in tables]) for f in ("option", "contact", "origin",
                                                                               "frame")))


def encode_states(table: OptionTable, rows: np.ndarray, com: np.ndarray,
                  linear_momentum: np.ndarray) -> dict[CaptureOption, tuple[np.ndarray, np.ndarray]]:
    """:func:`encode`'s output for queries given as table rows and states, all NumPy.

    Parameters
    ----------
    table
        The encoded capture options.
    rows
        ``(n,)`` the table row of each query.
    com, linear_momentum
        ``(n, 3)`` r₀ and l₀ of each query (world frame).

    Returns
    -------
    ``{option: (query indices, inputs (k, DIMENSIONS[option]))}``, equal to :func:`encode` of the same
    queries.
    """
    frame, options = table.frame[rows], table.option[rows]
    x = np.zeros((len(rows), 18))
    x[:, :12] = table.contact[rows]
    state = np.concatenate([np.einsum("nij,nj->ni", frame, np.asarray(com, dtype=float) - table.origin[rows]),
                            np.einsum("nij,nj->ni", frame, np.asarray(linear_momentum, dtype=float))], axis=1)
    zero = options == CaptureOption.ZERO_STEP
    x[~zero, 12:] = state[~zero]
    x[zero, 6:12] = state[zero]
    return by_option(options, x)


def duplicate_wrapped(x: np.ndarray, y: np.ndarray,
                      margin: float = DUPLICATE_MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """Training rows plus, for each row with an angle within ``margin`` of ±π, a copy with those angles ∓2π (§7.6)."""
    columns = list(ANGLE_COLUMNS[x.shape[1]])
    angles = x[:, columns]
    near = np.abs(angles) > math.pi - margin
    rows = np.flatnonzero(near.any(axis=1))
    copies = x[rows].copy()
    shifted = angles[rows] - 2.0 * math.pi * np.sign(angles[rows]) * near[rows]
    copies[:, columns] = shifted
    return np.concatenate([x, copies]), np.concatenate([y, y[rows]])


__all__ = ["ANGLE_COLUMNS", "DIMENSIONS", "DUPLICATE_MARGIN", "OptionTable", "capture_option", "duplicate_wrapped",
           "encode", "encode_query", "encode_rows", "encode_states", "foot_frames", "mirrored", "pose_features",
           "standing_foot", "tait_bryan_xyz"]
