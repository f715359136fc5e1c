"""Ch. VII §7.8.4: part of an offshore oil platform deck in a -X wind.

Top view (robot starts at the origin facing +X, goal at (6, 0))::

      y
    2.0 +========================================================+  bulkhead (wall)
        |                         [pipe]                 [box]   |
        |  start     shelter  +---------+                        |
    0.0 |   >>      (no wind) | cabinet |  <<< wind        goal  |
        |                     +---------+                        |
        |        [pipe column]                                   |
   -2.0 +========================================================+  bulkhead (wall)
       -1.0                  2.4      3.6                       7.0 -> x

The deck (four 2 m x 4 m grating plates) and the two bulkheads along its long
sides are contactable; the structures (the central electronics cabinet, a
pipe column, a pipe run along the +Y bulkhead, a junction box) are
non-contactable ``obstacles``. The wind pushes m·[-0.6|-0.7|-0.8, 0, 0]
(P = 1 % per 0.1 s) everywhere on the deck except the sheltered region just
downwind (-X) of the cabinet, ``x in [1.0, 2.4], |y| <= 0.8`` (four
disturbance boxes tile the deck around it).
"""
from __future__ import annotations

from typing import Any

from clamber.scenes._build import (
    box,
    box_top,
    document,
    foot_stance,
    goal,
    ground,
    pushes,
    region,
    vertical_wall,
    wall,
)

DECK_X = (-1.0, 7.0)
DECK_Y = (-2.0, 2.0)
CABINET = ((2.4, 3.6), (-0.8, 0.8), 2.0)   # x range, y range, height
SHELTER_X = (1.0, 2.4)
COM_Z = (0.0, 2.0)


def _deck(name: str, samples: list[list[float]], boxes: list[tuple[list[float], list[float]]]) -> dict[str, Any]:
    """The deck, bulkheads and structures, with the wind ``samples`` in the disturbance ``boxes``."""
    (x0, x1), (y0, y1) = DECK_X, DECK_Y
    surfaces = [ground(box_top(x, x + 2.0, y0, y1)) for x in (-1.0, 1.0, 3.0, 5.0)]
    surfaces += [
        wall(vertical_wall(x0, x1, y1, 0.0, 2.0, facing=-1.0)),
        wall(vertical_wall(x0, x1, y0, 0.0, 2.0, facing=1.0)),
    ]
    (cx0, cx1), (cy0, cy1), height = CABINET
    obstacles = [
        box([(cx0 + cx1) / 2, (cy0 + cy1) / 2, height / 2], [cx1 - cx0, cy1 - cy0, height]),  # electronics
        box([1.5, -1.75, 1.25], [0.3, 0.3, 2.5]),                      # vertical pipe column
        box([3.0, 1.8, 0.45], [5.0, 0.3, 0.3]),                        # pipe run along the +Y bulkhead
        box([6.2, 1.55, 0.5], [0.6, 0.5, 1.0]),                        # junction box
    ]
    disturbances = [{"region": region(lo, hi), "samples": samples, "probability": 0.01} for lo, hi in boxes]
    return document(name, surfaces, foot_stance(), goal(6.0, 0.0, 0.0),
                    obstacles=obstacles, disturbances=disturbances)


def oil_platform(seed: int = 0) -> dict[str, Any]:
    """Deck with bulkheads, a central cabinet that shelters the region behind it from the -X wind."""
    del seed
    (x0, x1), (y0, y1) = DECK_X, DECK_Y
    (_, _), (cy0, cy1), _ = CABINET
    (sx0, sx1), z0, z1 = SHELTER_X, COM_Z[0], COM_Z[1]
    boxes = [
        ([x0, y0, z0], [sx0, y1, z1]),          # -X of the shelter: the start area
        ([sx1, y0, z0], [x1, y1, z1]),          # from the cabinet's front to the +X edge
        ([sx0, y0, z0], [sx1, cy0, z1]),        # beside the shelter, -Y
        ([sx0, cy1, z0], [sx1, y1, z1]),        # beside the shelter, +Y
    ]
    return _deck("oil_platform", pushes([[-0.6, 0.0, 0.0], [-0.7, 0.0, 0.0], [-0.8, 0.0, 0.0]]), boxes)


def oil_platform_y_wind(seed: int = 0) -> dict[str, Any]:
    """The same deck in a +Y wind m·[0, 0.6|0.7|0.8, 0] (§7.8.4's second test).

    The cabinet shelters the strip on its +Y side, ``x in [2.4, 3.6]``,
    ``y in [0.8, 2.0]`` (three disturbance boxes tile the deck around it).
    """
    del seed
    (x0, x1), (y0, y1) = DECK_X, DECK_Y
    (cx0, cx1), (_, cy1), _ = CABINET
    z0, z1 = COM_Z
    boxes = [
        ([x0, y0, z0], [cx0, y1, z1]),          # -X of the cabinet
        ([cx1, y0, z0], [x1, y1, z1]),          # +X of the cabinet
        ([cx0, y0, z0], [cx1, cy1, z1]),        # upwind of the shelter (the cabinet and its -Y side)
    ]
    return _deck("oil_platform_y_wind", pushes([[0.0, 0.6, 0.0], [0.0, 0.7, 0.0], [0.0, 0.8, 0.0]]), boxes)


__all__ = ["oil_platform", "oil_platform_y_wind"]
