"""Building blocks shared by the scene generators.

Every helper returns plain Python data (lists of floats, dicts) ready for a
SPEC §1 document: no numpy scalars leak into a document. Rectangles are built
in a local frame ``R = [u, v, n]`` and listed counter-clockwise about ``n``,
so the right-hand-rule normal is ``n`` and points into free space.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

ENVIRONMENT_FORMAT = "clamber.environment/1"
#: Talos' mass (kg), used to turn the dissertation's ``m·v`` pushes into momenta.
ROBOT_MASS = 93.0
#: Goal radius of the dissertation (Ch. V: r_g = 0.2 m).
GOAL_RADIUS = 0.2
#: Decimals kept in documents (1 µm): far below the 5 mm planarity tolerance.
DECIMALS = 6

Point = Sequence[float]


def deg(angle: float) -> float:
    """Degrees to radians."""
    return math.radians(angle)


def rounded(values: Any) -> Any:
    """Round (nested) numbers to :data:`DECIMALS` as plain floats (``-0.0`` becomes ``0.0``)."""
    if isinstance(values, (list, tuple, np.ndarray)):
        return [rounded(v) for v in values]
    return round(float(values), DECIMALS) + 0.0


def rotation_rpy(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)``: roll about X, pitch about Y, then yaw about Z."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def frame_rectangle(center: Point, rotation: np.ndarray, size: tuple[float, float]) -> list[list[float]]:
    """Corners of a ``size = (along u, along v)`` rectangle centred at ``center`` in frame ``rotation``.

    The columns of ``rotation`` are ``u, v, n``; corners run counter-clockwise about ``n``.
    """
    a, b = size[0] / 2.0, size[1] / 2.0
    local = np.array([[-a, -b, 0.0], [a, -b, 0.0], [a, b, 0.0], [-a, b, 0.0]])
    return rounded(np.asarray(center, dtype=float) + local @ np.asarray(rotation).T)


def frame_polygon(center: Point, rotation: np.ndarray, points_2d: np.ndarray) -> list[list[float]]:
    """A CCW polygon given in the ``u``–``v`` plane of ``rotation``, placed at ``center``."""
    pts = np.column_stack([np.asarray(points_2d, dtype=float), np.zeros(len(points_2d))])
    return rounded(np.asarray(center, dtype=float) + pts @ np.asarray(rotation).T)


def box_top(x0: float, x1: float, y0: float, y1: float, z: float = 0.0) -> list[list[float]]:
    """A horizontal axis-aligned rectangle, CCW seen from above."""
    return rounded([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])


def ground(vertices: list[list[float]], friction: float | None = None) -> dict[str, Any]:
    """A walkable surface entry."""
    entry: dict[str, Any] = {"vertices": vertices, "kind": "ground"}
    if friction is not None:
        entry["friction"] = float(friction)
    return entry


def wall(vertices: list[list[float]], friction: float | None = None) -> dict[str, Any]:
    """A palm-contact surface entry."""
    entry: dict[str, Any] = {"vertices": vertices, "kind": "wall"}
    if friction is not None:
        entry["friction"] = float(friction)
    return entry


def wall_frame(normal: Point, lean: float = 0.0, twist: float = 0.0) -> np.ndarray:
    """Frame ``[u, v, n]`` of a wall facing the horizontal direction ``normal``; ``v`` is up.

    ``lean`` tilts the wall about its horizontal axis ``u`` (positive leans the
    top towards the free side), ``twist`` turns it about the vertical ``v``.
    """
    n = np.asarray(normal, dtype=float)
    n /= np.linalg.norm(n)
    v = np.array([0.0, 0.0, 1.0])
    u = np.cross(v, n)  # so that u x v = n
    base = np.column_stack([u, v, n])
    c, s = math.cos(lean), math.sin(lean)
    about_u = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])  # v tips towards +n for lean > 0
    c, s = math.cos(twist), math.sin(twist)
    about_v = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return base @ about_v @ about_u


def vertical_wall(x0: float, x1: float, y: float, z0: float, z1: float, facing: float) -> list[list[float]]:
    """An axis-aligned vertical wall in the plane ``y = const`` over ``[x0, x1] x [z0, z1]``.

    ``facing`` is the sign of the normal's y component (the free side).
    """
    if facing < 0:
        return rounded([[x0, y, z0], [x1, y, z0], [x1, y, z1], [x0, y, z1]])
    return rounded([[x1, y, z0], [x0, y, z0], [x0, y, z1], [x1, y, z1]])


def foot_stance(x: float = 0.0, y: float = 0.0, z: float = 0.0, half_width: float = 0.1) -> dict[str, Any]:
    """Both feet side by side at ``(x, y ± half_width, z)``, facing +X."""
    return {
        "left_foot": {"position": rounded([x, y + half_width, z]), "quaternion": [0.0, 0.0, 0.0, 1.0]},
        "right_foot": {"position": rounded([x, y - half_width, z]), "quaternion": [0.0, 0.0, 0.0, 1.0]},
    }


def goal(x: float, y: float, z: float, radius: float = GOAL_RADIUS) -> dict[str, Any]:
    return {"position": rounded([x, y, z]), "radius": float(radius)}


def box(center: Point, size: Point, yaw: float = 0.0) -> dict[str, Any]:
    """A box obstacle turned by ``yaw`` about Z."""
    return {"center": rounded(center), "size": rounded(size),
            "quaternion": rounded([0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)])}


def region(lo: Point, hi: Point) -> dict[str, Any]:
    """An axis-aligned box region given by its corners."""
    lo_a, hi_a = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return {"center": rounded((lo_a + hi_a) / 2.0), "size": rounded(hi_a - lo_a)}


def pushes(directions: Sequence[Point], mass: float = ROBOT_MASS) -> list[list[float]]:
    """Momentum changes ``m · v`` (kg m/s) for the dissertation's velocity-like samples."""
    return [rounded(np.asarray(d, dtype=float) * mass) for d in directions]


def document(name: str, surfaces: list[dict[str, Any]], start: dict[str, Any], goal_entry: dict[str, Any],
             *, friction: float = 0.5, obstacles: list[dict[str, Any]] | None = None,
             disturbances: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """Assemble a SPEC §1 document (optional sections only when non-empty)."""
    doc: dict[str, Any] = {"format": ENVIRONMENT_FORMAT, "name": name, "friction": float(friction),
                           "surfaces": surfaces, "start": start, "goal": goal_entry}
    if obstacles:
        doc["obstacles"] = obstacles
    if disturbances:
        doc["disturbances"] = disturbances
    return doc


# --- rubble ----------------------------------------------------------------------------------------

def tilted_tile(rng: np.random.Generator, center_xy: Point, size: tuple[float, float], max_tilt: float,
                z_base: float, z_jitter: float, yaw: float = 0.0) -> list[list[float]]:
    """A rectangle with roll and pitch uniform in ``±max_tilt`` (rad) about its centre.

    The centre height is ``z_base + U[0, z_jitter]``.
    """
    roll, pitch = rng.uniform(-max_tilt, max_tilt, size=2)
    z = z_base + rng.uniform(0.0, z_jitter)
    return frame_rectangle([center_xy[0], center_xy[1], z], rotation_rpy(roll, pitch, yaw), size)


def rubble_grid(rng: np.random.Generator, x0: float, y0: float, nx: int, ny: int,
                cell: tuple[float, float], *, crack: float = 0.02, max_tilt: float = deg(20.0),
                z_base: float = 0.0, z_jitter: float = 0.05) -> list[dict[str, Any]]:
    """``nx x ny`` tilted tiles on a grid of ``cell`` (m) cells from corner ``(x0, y0)``.

    Tiles are ``crack`` (m) smaller than their cells, so flat neighbours leave
    small cracks while tilted ones intersect or leave small steps.
    """
    tiles = []
    for i in range(nx):
        for j in range(ny):
            cx = x0 + (i + 0.5) * cell[0]
            cy = y0 + (j + 0.5) * cell[1]
            tiles.append(ground(tilted_tile(rng, (cx, cy), (cell[0] - crack, cell[1] - crack),
                                            max_tilt, z_base, z_jitter)))
    return tiles


def rubble_wall(rng: np.random.Generator, x0: float, x1: float, y: float, z0: float, z1: float,
                facing: float, *, pieces: tuple[int, int] = (3, 3), crack: float = 0.02,
                max_tilt: float = deg(20.0), max_offset: float = 0.05) -> list[dict[str, Any]]:
    """A wall patch in the plane ``y = const`` broken into ``pieces`` tilted quads.

    Each piece is turned about the wall's two in-plane axes uniformly in
    ``±max_tilt`` and pushed ``U[0, max_offset]`` (m) out into the free side.
    """
    normal = np.array([0.0, float(np.sign(facing)), 0.0])
    du = (x1 - x0) / pieces[0]
    dv = (z1 - z0) / pieces[1]
    out = []
    for i in range(pieces[0]):
        for k in range(pieces[1]):
            lean, twist = rng.uniform(-max_tilt, max_tilt, size=2)
            offset = rng.uniform(0.0, max_offset)
            center = [x0 + (i + 0.5) * du, y + normal[1] * offset, z0 + (k + 0.5) * dv]
            frame = wall_frame(normal, lean=lean, twist=twist)
            out.append(wall(frame_rectangle(center, frame, (du - crack, dv - crack))))
    return out


def random_convex_quad(rng: np.random.Generator, half: tuple[float, float], jitter: float) -> np.ndarray:
    """A random convex CCW quadrilateral around the origin: a rectangle with jittered corners.

    ``jitter`` is the largest corner shift as a fraction of the smaller half-side.
    """
    a, b = half
    base = np.array([[-a, -b], [a, -b], [a, b], [-a, b]])
    scale = jitter * min(a, b)
    for _ in range(50):
        pts = base + rng.uniform(-scale, scale, size=(4, 2))
        e1 = np.roll(pts, -1, axis=0) - pts
        e2 = np.roll(pts, -2, axis=0) - np.roll(pts, -1, axis=0)
        cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        if np.all(cross > 0.05 * a * b):
            return pts
    return base  # pragma: no cover - a rectangle's corners jittered by < half a side stay convex
