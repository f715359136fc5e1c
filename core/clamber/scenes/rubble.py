"""Seeded rubble scenes: random surfaces (Ch. IV), rubble field and corridor (Ch. VI), rubble with wall (Ch. VII).

Every scene starts on a flat start patch with the feet at ``(0, ±0.1, 0)``,
facing +X, and ends on a flat goal patch; the rubble between them is drawn
from ``numpy.random.default_rng(seed)``.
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
    frame_rectangle,
    goal,
    ground,
    pushes,
    random_convex_quad,
    region,
    rotation_rpy,
    rubble_grid,
    tilted_tile,
    vertical_wall,
    wall,
    wall_frame,
)

#: Start patch ``x`` range shared by the rubble scenes (the feet stand at x = 0).
START_X = (-0.5, 0.25)


# --- Ch. IV §4.6.1 -----------------------------------------------------------------------------------

RS_TILT = deg(20.0)
RS_ROWS = (-0.4, 0.0, 0.4)   # lateral centres of the surface rows (m)
RS_SPACING = 0.4             # longitudinal spacing of the jittered grid (m)


def random_surfaces(seed: int = 0) -> dict[str, Any]:
    """Randomly tilted convex quadrilaterals, 2–4 m from start to goal, overlapping one another.

    The field between the flat start and goal patches is a jittered grid of
    quadrilaterals (3 rows, 0.4 m apart) of 0.36–0.56 m sides, yaw ±30°,
    roll and pitch ±20°, centre height 0–0.08 m, plus about 1.5 extra
    surfaces per metre scattered on top; they intersect and cover parts of
    each other. Tilted wall-like quadrilaterals for the palms stand beside the
    path at 0.65–0.8 m on either side (each 1 m segment present with
    probability 0.7).
    """
    rng = np.random.default_rng(seed)
    length = float(rng.uniform(2.0, 4.0))  # start (x = 0) to goal
    x_lo, x_hi = START_X[1], length - 0.3
    surfaces = [ground(box_top(START_X[0], START_X[1], -0.5, 0.5))]

    def quad(cx: float, cy: float) -> dict[str, Any]:
        half = tuple(rng.uniform(0.18, 0.28, size=2))
        pts = random_convex_quad(rng, half, jitter=0.3)
        roll, pitch = rng.uniform(-RS_TILT, RS_TILT, size=2)
        yaw = rng.uniform(-deg(30.0), deg(30.0))
        z = rng.uniform(0.0, 0.08)
        rotation = rotation_rpy(roll, pitch, yaw)
        # keep the field off the feet on the start patch and off the goal patch's centre
        extent_x = pts @ rotation[0, :2]
        cx += max(0.0, (x_lo - 0.05) - (cx + extent_x.min())) - max(0.0, (cx + extent_x.max()) - (x_hi + 0.05))
        return ground(frame_polygon([cx, cy, z], rotation, pts))

    count = max(1, int(round((x_hi - x_lo) / RS_SPACING)))
    step = (x_hi - x_lo) / count
    for i in range(count):
        for row in RS_ROWS:
            cx = x_lo + (i + 0.5) * step + rng.uniform(-0.06, 0.06)
            cy = row + rng.uniform(-0.06, 0.06)
            surfaces.append(quad(cx, cy))
    for _ in range(int(round(1.5 * (x_hi - x_lo)))):
        surfaces.append(quad(rng.uniform(x_lo + 0.1, x_hi - 0.1), rng.uniform(-0.45, 0.45)))
    surfaces.append(ground(box_top(x_hi, length + 0.45, -0.5, 0.5)))

    # palm walls: 1 m segments on both sides, leaning and twisted up to ±15°
    segments = int(math.ceil((length + 0.5) / 1.0))
    for side in (1.0, -1.0):
        for k in range(segments):
            if rng.uniform() > 0.7:
                continue
            lean, twist = rng.uniform(-deg(15.0), deg(15.0), size=2)
            y = side * rng.uniform(0.65, 0.8)
            center = [-0.2 + (k + 0.5) * 1.0, y, 1.25]
            frame = wall_frame([0.0, -side, 0.0], lean=lean, twist=twist)
            surfaces.append(wall(frame_rectangle(center, frame, (0.95, 1.5))))
    return document("random_surfaces", surfaces, foot_stance(), goal(length, 0.0, 0.0))


# --- Ch. VI §6.7.3 / §6.7.4 ----------------------------------------------------------------------------

RUBBLE_TILT = deg(20.0)
RUBBLE_FIELD_COUNT = 14


def _rubble_path(rng: np.random.Generator, columns: int, column_length: float,
                 half_width: float, rows: int = 2) -> tuple[list[dict[str, Any]], float]:
    """Start patch, ``columns x rows`` tilted tiles (±20° in X and Y), goal patch; returns (surfaces, x_end)."""
    x0 = START_X[1]
    surfaces = [ground(box_top(START_X[0], x0, -0.5, 0.5))]
    surfaces += rubble_grid(rng, x0, -half_width, columns, rows, (column_length, 2.0 * half_width / rows),
                            max_tilt=RUBBLE_TILT, z_jitter=0.05)
    x_end = x0 + columns * column_length
    surfaces.append(ground(box_top(x_end, x_end + 0.75, -0.5, 0.5)))
    return surfaces, x_end


def rubble_field(seed: int = 0) -> dict[str, Any]:
    """14 convex rubble tiles (7 x 2, 0.38 x 0.48 m, roll/pitch ±20°) between flat start and goal patches.

    The document holds 16 surfaces: ``surfaces[0]`` is the start patch,
    ``surfaces[1:15]`` the 14 rubble tiles of §6.7.3, ``surfaces[15]`` the goal
    patch; the goal is 3.4 m from the start.
    """
    rng = np.random.default_rng(seed)
    surfaces, _ = _rubble_path(rng, 7, 0.4, 0.5)
    assert len(surfaces) == RUBBLE_FIELD_COUNT + 2
    return document("rubble_field", surfaces, foot_stance(), goal(3.4, 0.0, 0.0))


CORRIDOR_WALL_Y = 0.65


def rubble_corridor(seed: int = 0) -> dict[str, Any]:
    """A rubble path (8 x 2 tiles, ±20°) between two walls of leaning panels at about ±0.65 m.

    Each side has four 1 m wall panels (z 0.5–2.0 m) at ``|y|`` in
    0.62–0.70 m, leaning and twisted up to ±8°; goal 3.8 m ahead.
    """
    rng = np.random.default_rng(seed)
    surfaces, x_end = _rubble_path(rng, 8, 0.4, 0.55)
    for side in (1.0, -1.0):
        for k in range(4):
            lean, twist = rng.uniform(-deg(8.0), deg(8.0), size=2)
            y = side * rng.uniform(CORRIDOR_WALL_Y - 0.03, CORRIDOR_WALL_Y + 0.05)
            frame = wall_frame([0.0, -side, 0.0], lean=lean, twist=twist)
            surfaces.append(wall(frame_rectangle([-0.25 + (k + 0.5) * 1.0, y, 1.25], frame, (0.98, 1.5))))
    return document("rubble_corridor", surfaces, foot_stance(), goal(x_end + 0.35, 0.0, 0.0))


# --- Ch. VII §7.8.3 ------------------------------------------------------------------------------------

RW_TILT = deg(20.0)
RW_WALL_Y = 1.1
RW_LENGTH, RW_WIDTH = 2.0, 1.8          # the corridor (m), x from 0 to 2.0, |y| <= 0.9
RW_STONES = (4, 4)
RW_STONE = (0.35, 0.3)                  # stepping stone size (m) along x, y
RW_STONES_X = (0.2, 1.6)                # the stones' extent along x; the landing beyond holds the goal
RW_GOAL_X = 1.8


def rubble_with_wall(seed: int = 0) -> dict[str, Any]:
    """Rubble with wall (§7.8.3): a 2.0 x 1.8 m corridor of 4 x 4 stepping stones beside a wall at y = 1.1 m.

    The stones (0.35 x 0.3 m) sit on a 0.35 x 0.45 m grid over x 0.2–1.6 m,
    |y| <= 0.9 m (0.15 m gaps across), each at z ±0.05 m and tilted up to
    ±20° in roll and pitch; a flat start pad (x −0.25–0.2) and landing (x
    1.6–2.0, goal (1.8, 0)) span the corridor's width. The wall plane
    y = 1.1 m (x −0.25–2.0, z 0–2.2) is out of palm reach from the straight
    line y = 0, so a capturability-aware planner has to move towards it.
    Pushes m·[0, 0.5|0.6|0.7|0.8, 0] (towards the wall, weight 0.25 each)
    with P = 1 % per 0.1 s over the whole corridor.
    """
    rng = np.random.default_rng(seed)
    half = RW_WIDTH / 2.0
    (sx0, sx1), (nx, ny) = RW_STONES_X, RW_STONES
    cell = ((sx1 - sx0) / nx, RW_WIDTH / ny)
    surfaces = [ground(box_top(-0.25, sx0, -half, half))]
    for i in range(nx):
        for j in range(ny):
            center = (sx0 + (i + 0.5) * cell[0], -half + (j + 0.5) * cell[1])
            surfaces.append(ground(tilted_tile(rng, center, RW_STONE, RW_TILT, -0.05, 0.1)))
    surfaces.append(ground(box_top(sx1, RW_LENGTH, -half, half)))
    surfaces.append(wall(vertical_wall(-0.25, RW_LENGTH, RW_WALL_Y, 0.0, 2.2, facing=-1.0)))
    disturbances = [{
        "region": region([-0.5, -half - 0.3, 0.0], [RW_LENGTH + 0.25, RW_WALL_Y, 2.0]),
        "samples": pushes([[0.0, v, 0.0] for v in (0.5, 0.6, 0.7, 0.8)]),
        "probability": 0.01,
    }]
    return document("rubble_with_wall", surfaces, foot_stance(), goal(RW_GOAL_X, 0.0, 0.0),
                    disturbances=disturbances)


__all__ = ["random_surfaces", "rubble_field", "rubble_corridor", "rubble_with_wall"]
