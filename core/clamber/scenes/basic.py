"""Deterministic scenes: flat ground, stairs, the SPEC example, wide gap, steep slope, narrow strip.

The robot starts at the origin facing +X with its feet at ``y = ±0.1``; the
seed is accepted (the registry calls every generator with one) and ignored.
"""
from __future__ import annotations

import math
from typing import Any

from clamber.scenes._build import (
    box_top,
    deg,
    document,
    foot_stance,
    goal,
    ground,
    pushes,
    region,
    rounded,
    wall,
)


def flat(seed: int = 0) -> dict[str, Any]:
    """One flat ground rectangle, goal 3 m ahead."""
    del seed
    return document("flat", [ground(box_top(-1.0, 4.0, -1.5, 1.5))], foot_stance(), goal(3.0, 0.0, 0.0))


STAIR_COUNT = 5
STAIR_DEPTH = 0.3
STAIR_RISE = 0.13
STAIR_WIDTH = 1.6


def stairs(seed: int = 0) -> dict[str, Any]:
    """Start floor, five 0.3 m deep steps and a 1.5 m landing, each 0.13 m higher than the last.

    Only the treads are surfaces (risers are not contact surfaces and are left out).
    """
    del seed
    half = STAIR_WIDTH / 2.0
    x = 0.5
    surfaces = [ground(box_top(-1.0, x, -half, half, 0.0))]
    for k in range(1, STAIR_COUNT + 1):
        surfaces.append(ground(box_top(x, x + STAIR_DEPTH, -half, half, k * STAIR_RISE)))
        x += STAIR_DEPTH
    top = (STAIR_COUNT + 1) * STAIR_RISE
    surfaces.append(ground(box_top(x, x + 1.5, -half, half, top)))
    return document("stairs", surfaces, foot_stance(), goal(x + 0.75, 0.0, top))


def walk_flat_with_wall(seed: int = 0) -> dict[str, Any]:
    """``shared/examples/walk_flat_with_wall.yaml`` (SPEC §4), reproduced verbatim."""
    del seed
    surfaces = [
        ground([[-0.5, -1.0, 0.0], [3.0, -1.0, 0.0], [3.0, 1.0, 0.0], [-0.5, 1.0, 0.0]]),
        wall([[0.0, 0.6, 0.0], [3.0, 0.6, 0.0], [3.0, 0.6, 2.0], [0.0, 0.6, 2.0]]),
    ]
    return document("walk_flat_with_wall", surfaces, foot_stance(), goal(1.2, 0.0, 0.0))


GAP_START = 1.0
GAP_WIDTH = 0.5


def wide_gap(seed: int = 0) -> dict[str, Any]:
    """Two ground rectangles separated by a 0.5 m gap across the path (x in [1.0, 1.5])."""
    del seed
    surfaces = [
        ground(box_top(-1.0, GAP_START, -1.0, 1.0)),
        ground(box_top(GAP_START + GAP_WIDTH, 3.5, -1.0, 1.0)),
    ]
    return document("wide_gap", surfaces, foot_stance(), goal(2.5, 0.0, 0.0))


SLOPE_ANGLE = deg(30.0)
SLOPE_LENGTH = 3.0  # along the surface
WALKABLE_SLOPE_ANGLE = deg(25.0)


def _slope(name: str, angle: float) -> dict[str, Any]:
    """Flat start platform at z = 0, a 3 m long (along its surface) slope of ``angle`` down, a flat landing.

    The slope descends from x = 0.5 to x = 0.5 + 3 cos(angle).
    """
    x0 = 0.5
    x1 = x0 + SLOPE_LENGTH * math.cos(angle)
    z1 = -SLOPE_LENGTH * math.sin(angle)
    surfaces = [
        ground(box_top(-1.0, x0, -1.0, 1.0, 0.0)),
        ground(rounded([[x0, -1.0, 0.0], [x1, -1.0, z1], [x1, 1.0, z1], [x0, 1.0, 0.0]])),
        ground(box_top(x1, x1 + 1.5, -1.0, 1.0, z1)),
    ]
    return document(name, surfaces, foot_stance(), goal(x1 + 0.75, 0.0, z1))


def steep_slope(seed: int = 0) -> dict[str, Any]:
    """The §6.7.2 slope: 30° down over 3 m (x from 0.5 to 3.098, a 1.5 m drop), friction 0.5.

    tan 30° = 0.577 > μ = 0.5: no contact force on the slope can hold the
    weight, statically or on average over a step (docs/plugins/dynamics.md).
    """
    del seed
    return _slope("steep_slope", SLOPE_ANGLE)


def slope_25(seed: int = 0) -> dict[str, Any]:
    """As :func:`steep_slope` at 25°, just inside the μ = 0.5 friction cone (atan 0.5 = 26.6°)."""
    del seed
    return _slope("slope_25", WALKABLE_SLOPE_ANGLE)


NARROW_WIDTH = 0.7
NARROW_LENGTH = 2.2


def narrow_flat(seed: int = 0) -> dict[str, Any]:
    """A 0.7 m wide, 2.2 m long flat strip (§7.8.2); lateral pushes m·[0, ±0.6, 0] with P = 1 % per 0.1 s.

    The strip runs from x = −0.3 to 1.9 m; the goal is 1.5 m ahead of the start.
    """
    del seed
    half = NARROW_WIDTH / 2.0
    x0, x1 = -0.3, -0.3 + NARROW_LENGTH
    disturbances = [{
        "region": region([x0 - 0.25, -0.75, 0.0], [x1 + 0.25, 0.75, 2.0]),
        "samples": pushes([[0.0, 0.6, 0.0], [0.0, -0.6, 0.0]]),
        "probability": 0.01,
    }]
    return document("narrow_flat", [ground(box_top(x0, x1, -half, half))], foot_stance(),
                    goal(x1 - 0.4, 0.0, 0.0), disturbances=disturbances)


__all__ = ["flat", "stairs", "walk_flat_with_wall", "wide_gap", "steep_slope", "slope_25", "narrow_flat"]
