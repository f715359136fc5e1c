"""Seeded two-room scenes of Ch. V §5.11: two corridors, two staircases.

Layout (top view, robot walks towards +X)::

      y
      ^   lower room        corridor A (row 2)        upper room
    2.25 +-----------+=========================+-----------+
         |           |                         |           |
    0.75 |           +=========================+           |
         |   start   |      (no floor)         |   goal    |
   -0.75 |           +=========================+           |
         |           |                         |           |
   -2.25 +-----------+=========================+-----------+
        -1.5        1.5     corridor B (row 0) 6.0        9.0  -> x

Everything is built of 1.5 m x 1.5 m patches, each flat or rubble with
probability 1/2 (rubble: 3 x 3 tiles of 0.48 m, roll and pitch uniform in
±20°, centre 0–0.05 m above the patch). Both sides of each corridor patch
carry a 1.5 m x 1.5 m wall patch (z 0.5–2.0 m above the local floor) made the
same way: one vertical quad, or 3 x 3 pieces tilted ±20° about the wall's
in-plane axes. The start (feet at ``y0 ± 0.1``, facing +X) is a random point
in a random patch of the lower room and the goal a random point in a random
patch of the upper room; those two patches are always flat (the loader needs
the feet on a surface, and the goal must be on a walking surface).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from clamber.scenes._build import (
    box_top,
    deg,
    document,
    foot_stance,
    goal,
    ground,
    rubble_grid,
    rubble_wall,
    vertical_wall,
    wall,
)

PATCH = 1.5
ROOM_COLUMNS = 2          # along X
ROWS = 3                  # along Y
CORRIDOR_COLUMNS = 3
CORRIDOR_ROWS = (0, 2)
X0 = -1.5                 # lower room's -X edge
Y0 = -1.5 * PATCH         # -2.25
TILT = deg(20.0)
WALL_Z = (0.5, 2.0)
STAIRS = 9


def _floor_patch(rng: np.random.Generator, x0: float, y0: float, z: float, flat: bool | None = None,
                 size: tuple[float, float] = (PATCH, PATCH), tiles: tuple[int, int] = (3, 3)
                 ) -> list[dict[str, Any]]:
    """A flat patch or a rubble patch, chosen with probability 1/2 unless ``flat`` forces it."""
    is_flat = bool(rng.uniform() < 0.5) if flat is None else flat
    if is_flat:
        return [ground(box_top(x0, x0 + size[0], y0, y0 + size[1], z))]
    cell = (size[0] / tiles[0], size[1] / tiles[1])
    return rubble_grid(rng, x0, y0, tiles[0], tiles[1], cell, max_tilt=TILT, z_base=z, z_jitter=0.05)


def _wall_patch(rng: np.random.Generator, x0: float, y: float, z: float, facing: float) -> list[dict[str, Any]]:
    if rng.uniform() < 0.5:
        return [wall(vertical_wall(x0, x0 + PATCH, y, z + WALL_Z[0], z + WALL_Z[1], facing))]
    return rubble_wall(rng, x0, x0 + PATCH, y, z + WALL_Z[0], z + WALL_Z[1], facing, max_tilt=TILT)


def _point_in_patch(rng: np.random.Generator, x0: float, y0: float, margin: float) -> tuple[float, float]:
    return (float(rng.uniform(x0 + margin, x0 + PATCH - margin)),
            float(rng.uniform(y0 + margin, y0 + PATCH - margin)))


def _rooms(rng: np.random.Generator, rise: float, name: str, staircase: bool) -> dict[str, Any]:
    corridor_x0 = X0 + ROOM_COLUMNS * PATCH
    upper_x0 = corridor_x0 + CORRIDOR_COLUMNS * PATCH
    start_patch = (int(rng.integers(ROOM_COLUMNS)), int(rng.integers(ROWS)))
    goal_patch = (int(rng.integers(ROOM_COLUMNS)), int(rng.integers(ROWS)))
    # the feet (0.22 x 0.13 m at y0 ± 0.1) stay 0.1 m inside the start patch
    sx, sy = _point_in_patch(rng, X0 + start_patch[0] * PATCH, Y0 + start_patch[1] * PATCH, 0.3)
    gx, gy = _point_in_patch(rng, upper_x0 + goal_patch[0] * PATCH, Y0 + goal_patch[1] * PATCH, 0.3)

    start_surfaces: list[dict[str, Any]] = []
    surfaces: list[dict[str, Any]] = []
    for i in range(ROOM_COLUMNS):
        for j in range(ROWS):
            patch = _floor_patch(rng, X0 + i * PATCH, Y0 + j * PATCH, 0.0,
                                 flat=True if (i, j) == start_patch else None)
            (start_surfaces if (i, j) == start_patch else surfaces).extend(patch)
    step_depth = CORRIDOR_COLUMNS * PATCH / STAIRS
    for row in CORRIDOR_ROWS:
        y0 = Y0 + row * PATCH
        for c in range(CORRIDOR_COLUMNS):
            x0 = corridor_x0 + c * PATCH
            if staircase:
                per = STAIRS // CORRIDOR_COLUMNS
                for k in range(per):
                    n = c * per + k + 1  # stair number 1..9, the 9th flush with the upper room
                    surfaces += _floor_patch(rng, x0 + k * step_depth, y0, n * rise / STAIRS,
                                             size=(step_depth, PATCH), tiles=(1, 3))
                wall_z = (c * per + (per + 1) / 2.0) * rise / STAIRS  # middle stair of this patch
            else:
                surfaces += _floor_patch(rng, x0, y0, 0.0)
                wall_z = 0.0
            surfaces += _wall_patch(rng, x0, y0, wall_z, facing=1.0)
            surfaces += _wall_patch(rng, x0, y0 + PATCH, wall_z, facing=-1.0)
    for i in range(ROOM_COLUMNS):
        for j in range(ROWS):
            surfaces += _floor_patch(rng, upper_x0 + i * PATCH, Y0 + j * PATCH, rise,
                                     flat=True if (i, j) == goal_patch else None)
    return document(name, start_surfaces + surfaces, foot_stance(sx, sy, 0.0), goal(gx, gy, rise))


def two_corridor(seed: int = 0) -> dict[str, Any]:
    """Ch. V §5.11.1: two 3 m x 4.5 m rooms joined by two parallel 4.5 m corridors, all of random patches."""
    return _rooms(np.random.default_rng(seed), 0.0, "two_corridor", staircase=False)


def two_staircase(seed: int = 0) -> dict[str, Any]:
    """Ch. V §5.11.2: as two_corridor, the upper room raised U[1.0, 1.5] m over 9 stairs per corridor."""
    rng = np.random.default_rng(seed)
    rise = float(rng.uniform(1.0, 1.5))
    return _rooms(rng, rise, "two_staircase", staircase=True)


__all__ = ["two_corridor", "two_staircase"]
