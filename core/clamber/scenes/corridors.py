"""Seeded two-room scenes of Ch. V §5.11: two corridors, two staircases.

Layout (top view, robot walks towards +X; 1.5 m patches)::

      y
      ^      lower room            corridor (row 3)             upper room
    3.0 +------------------+============================+------------------+
        |                  door                         door               |
    1.5 |                  +============================+                  |
        |   start          |                            |        goal      |
        |                  |        (no floor)          |                  |
   -1.5 |                  +============================+                  |
        |                  door                         door               |
   -3.0 +------------------+============================+------------------+
      -1.5                3.0      corridor (row 0)    7.5               12.0  -> x

The parameters are the text's (§5.11.1–2) where it gives them and the
released code's (``environment_handler.py`` of Traversability-Based-Contact-
Space-Planner) for the details it leaves out:

* rooms 4.5 m × 6 m (3 × 4 patches), corridors 4.5 m long and one patch
  (1.5 m) wide along the rooms' first and last rows;
* every 1.5 m × 1.5 m patch is flat or rubble with probability 1/2; a rubble
  patch is 3 × 3 quads at 0.5 m spacing (code), each centred on its grid point
  at height U[−0.05, 0.05] m, roll and pitch U[−20°, 20°] (text), yaw
  U[−180°, 180°], its four corners at radius U[0.35, 0.45] m and angle
  U[22.5°, 67.5°] + k·90° (code), so neighbouring quads overlap;
* walls (text: "generated in the same manner") along both sides of each
  corridor and around both rooms, with door gaps where the corridors meet
  the rooms (code); a wall patch is flat with probability 1/2: one vertical
  quad 1.5 m long from 0.95 to 1.95 m above the local floor (code: 1 m tall,
  centred at 1.45 m), else three quads at 0.5 m spacing, centre 1.35–1.55 m
  up, leaning U[−20°, 20°] about both in-plane axes and turned U[−180°, 180°]
  about their normal, corners as the floor quads' (code);
* staircase: the upper room raised U[1, 1.5] m (text), 9 stairs per corridor,
  0.5 m deep and 1.5 m wide (code); stair ``k = 0 … 8`` at ``k · rise / 9``
  (the first flush with the lower room, the last rise up into the upper
  room: 9 equal rises, the code's layout); each stair flat or rubble (1 × 3
  quads) with probability 1/2; the corridor walls follow the stairs' slope
  (flat wall patches as parallelograms, rubble quads raised along it; code).

Choices of this implementation: each flat patch is its own surface (the code
merges connected flat patches into non-convex polygons; SPEC §1 surfaces are
convex); the start (feet at ``y0 ± 0.1``, facing +X) is a random point of a
random patch of the lower room and the goal a random point of a random patch
of the upper room, both at least 0.45 m inside a patch that is forced flat
(the feet and the goal then lie outside the 0.45 m reach of any rubble quad of
a neighbouring patch, on the top surface there).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from clamber.scenes._build import (
    box_top,
    deg,
    document,
    foot_stance,
    frame_polygon,
    goal,
    ground,
    rotation_rpy,
    rounded,
    wall,
    wall_frame,
)

PATCH = 1.5
ROOM_COLUMNS = 3          # along X: 4.5 m
ROOM_ROWS = 4             # along Y: 6 m
CORRIDOR_COLUMNS = 3      # 4.5 m
CORRIDOR_ROWS = (0, ROOM_ROWS - 1)
X0 = -1.5                 # lower room's -X edge
Y0 = -ROOM_ROWS * PATCH / 2.0   # -3.0
RUBBLE_SPACING = 0.5
RUBBLE_Z = 0.05           # centre height ±
TILT = deg(20.0)
CORNER_RADIUS = (0.35, 0.45)
CORNER_BANDS = deg(22.5), deg(67.5)   # + k * 90°
FLAT_WALL_Z = (0.95, 1.95)
RUBBLE_WALL_Z = (1.35, 1.55)
STAIRS = 9
STAIR_DEPTH = CORRIDOR_COLUMNS * PATCH / STAIRS   # 0.5 m
RISE = (1.0, 1.5)
START_MARGIN = 0.45


def _quad_outline(rng: np.random.Generator) -> np.ndarray:
    """The code's random quad: one corner per quadrant band, at radius U[0.35, 0.45] m (convex, CCW)."""
    radius = rng.uniform(*CORNER_RADIUS, size=4)
    angle = rng.uniform(*CORNER_BANDS, size=4) + np.arange(4) * (math.pi / 2.0)
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])


def _rubble_quad(rng: np.random.Generator, x: float, y: float, z: float) -> dict[str, Any]:
    """A floor quad centred at ``(x, y, z + U[−0.05, 0.05])``, roll/pitch U[±20°], yaw U[±180°]."""
    dz, roll, pitch = rng.uniform(-RUBBLE_Z, RUBBLE_Z), rng.uniform(-TILT, TILT), rng.uniform(-TILT, TILT)
    yaw = rng.uniform(-math.pi, math.pi)
    return ground(frame_polygon([x, y, z + dz], rotation_rpy(roll, pitch, yaw), _quad_outline(rng)))


def _floor_patch(rng: np.random.Generator, x0: float, y0: float, z: float, flat: bool | None = None,
                 size: tuple[float, float] = (PATCH, PATCH)) -> list[dict[str, Any]]:
    """A flat patch or a rubble patch (quads at 0.5 m spacing), flat with probability 1/2 unless forced."""
    is_flat = bool(rng.uniform() < 0.5) if flat is None else flat
    if is_flat:
        return [ground(box_top(x0, x0 + size[0], y0, y0 + size[1], z))]
    nx, ny = round(size[0] / RUBBLE_SPACING), round(size[1] / RUBBLE_SPACING)
    return [_rubble_quad(rng, x0 + (i + 0.5) * RUBBLE_SPACING, y0 + (j + 0.5) * RUBBLE_SPACING, z)
            for i in range(nx) for j in range(ny)]


def _wall_patch(rng: np.random.Generator, start: np.ndarray, direction: np.ndarray, normal: np.ndarray,
                z0: float, slope: float = 0.0) -> list[dict[str, Any]]:
    """One 1.5 m wall patch from ``start`` along the horizontal unit ``direction``, facing ``normal``.

    The local floor is at ``z0 + slope · s`` at distance ``s`` along the wall.
    """
    if rng.uniform() < 0.5:
        lo, hi = FLAT_WALL_Z
        end = start + PATCH * direction
        z_end = z0 + slope * PATCH
        corners = [[*start, z0 + lo], [*end, z_end + lo], [*end, z_end + hi], [*start, z0 + hi]]
        if direction[0] * normal[1] - direction[1] * normal[0] > 0:   # counter-clockwise about the normal
            corners = corners[::-1]
        return [wall(rounded(corners))]
    quads = []
    for k in range(round(PATCH / RUBBLE_SPACING)):
        s = (k + 0.5) * RUBBLE_SPACING
        height = rng.uniform(*RUBBLE_WALL_Z)
        lean, twist, spin = rng.uniform(-TILT, TILT), rng.uniform(-TILT, TILT), rng.uniform(-math.pi, math.pi)
        frame = wall_frame([normal[0], normal[1], 0.0], lean=lean, twist=twist) @ rotation_rpy(yaw=spin)
        centre = [*(start + s * direction), z0 + slope * s + height]
        quads.append(wall(frame_polygon(centre, frame, _quad_outline(rng))))
    return quads


def _room(rng: np.random.Generator, x0: float, z: float, doors_at_x: float, forced: tuple[int, int] | None
          ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """A 4.5 m × 6 m room's floor (the ``forced`` patch flat, returned apart) and walls, doors on one side."""
    forced_floor: list[dict[str, Any]] = []
    surfaces: list[dict[str, Any]] = []
    for i in range(ROOM_COLUMNS):
        for j in range(ROOM_ROWS):
            patch = _floor_patch(rng, x0 + i * PATCH, Y0 + j * PATCH, z, flat=True if (i, j) == forced else None)
            (forced_floor if (i, j) == forced else surfaces).extend(patch)
    x1 = x0 + ROOM_COLUMNS * PATCH
    y1 = Y0 + ROOM_ROWS * PATCH
    ex, ey = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    for i in range(ROOM_COLUMNS):   # the long sides at y = ±3 face the room
        surfaces += _wall_patch(rng, np.array([x0 + i * PATCH, Y0]), ex, ey, z)
        surfaces += _wall_patch(rng, np.array([x0 + i * PATCH, y1]), ex, -ey, z)
    for x, facing in ((x0, ex), (x1, -ex)):
        for j in range(ROOM_ROWS):
            if not (math.isclose(x, doors_at_x) and j in CORRIDOR_ROWS):
                surfaces += _wall_patch(rng, np.array([x, Y0 + j * PATCH]), ey, facing, z)
    return forced_floor, surfaces


def _corridor(rng: np.random.Generator, x0: float, row: int, rise: float, staircase: bool
              ) -> list[dict[str, Any]]:
    """A 4.5 m corridor (or 9-stair staircase) along room row ``row`` with walls on both sides."""
    y0 = Y0 + row * PATCH
    surfaces: list[dict[str, Any]] = []
    if staircase:
        for k in range(STAIRS):
            surfaces += _floor_patch(rng, x0 + k * STAIR_DEPTH, y0, k * rise / STAIRS, size=(STAIR_DEPTH, PATCH))
    else:
        for c in range(CORRIDOR_COLUMNS):
            surfaces += _floor_patch(rng, x0 + c * PATCH, y0, 0.0)
    slope = rise / (CORRIDOR_COLUMNS * PATCH) if staircase else 0.0
    ex, ey = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    for c in range(CORRIDOR_COLUMNS):
        z = slope * c * PATCH
        surfaces += _wall_patch(rng, np.array([x0 + c * PATCH, y0]), ex, ey, z, slope)
        surfaces += _wall_patch(rng, np.array([x0 + c * PATCH, y0 + PATCH]), ex, -ey, z, slope)
    return surfaces


def _point_in_patch(rng: np.random.Generator, x0: float, y0: float) -> tuple[float, float]:
    return (float(rng.uniform(x0 + START_MARGIN, x0 + PATCH - START_MARGIN)),
            float(rng.uniform(y0 + START_MARGIN, y0 + PATCH - START_MARGIN)))


def _rooms(rng: np.random.Generator, rise: float, name: str, staircase: bool) -> dict[str, Any]:
    corridor_x0 = X0 + ROOM_COLUMNS * PATCH
    upper_x0 = corridor_x0 + CORRIDOR_COLUMNS * PATCH
    start_patch = (int(rng.integers(ROOM_COLUMNS)), int(rng.integers(ROOM_ROWS)))
    goal_patch = (int(rng.integers(ROOM_COLUMNS)), int(rng.integers(ROOM_ROWS)))
    sx, sy = _point_in_patch(rng, X0 + start_patch[0] * PATCH, Y0 + start_patch[1] * PATCH)
    gx, gy = _point_in_patch(rng, upper_x0 + goal_patch[0] * PATCH, Y0 + goal_patch[1] * PATCH)

    start_floor, lower = _room(rng, X0, 0.0, corridor_x0, start_patch)
    corridors = [s for row in CORRIDOR_ROWS for s in _corridor(rng, corridor_x0, row, rise, staircase)]
    goal_floor, upper = _room(rng, upper_x0, rise, upper_x0, goal_patch)
    return document(name, start_floor + lower + corridors + goal_floor + upper,
                    foot_stance(sx, sy, 0.0), goal(gx, gy, rise))


def two_corridor(seed: int = 0) -> dict[str, Any]:
    """Ch. V §5.11.1: two 4.5 m × 6 m rooms joined by two parallel 4.5 m corridors, all of random patches."""
    return _rooms(np.random.default_rng(seed), 0.0, "two_corridor", staircase=False)


def two_staircase(seed: int = 0) -> dict[str, Any]:
    """Ch. V §5.11.2: as two_corridor, the upper room raised U[1.0, 1.5] m over 9 stairs per corridor."""
    rng = np.random.default_rng(seed)
    rise = float(rng.uniform(*RISE))
    return _rooms(rng, rise, "two_staircase", staircase=True)


__all__ = ["two_corridor", "two_staircase"]
