"""Rigid-body and planar-polygon geometry used throughout clamber.

Conventions (SPEC §2): quaternions are ``[x, y, z, w]``; rotation matrices map
frame coordinates to world coordinates (``T_world_frame``); angles in radians.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]

Z_AXIS = np.array([0.0, 0.0, 1.0])


def quaternion_to_matrix(quaternion: FloatArray) -> FloatArray:
    """Rotation matrix of a unit quaternion ``[x, y, z, w]``."""
    return Rotation.from_quat(np.asarray(quaternion, dtype=float)).as_matrix()


def matrix_to_quaternion(rotation: FloatArray) -> FloatArray:
    """Unit quaternion ``[x, y, z, w]`` of a rotation matrix, with ``w >= 0``."""
    q = Rotation.from_matrix(rotation).as_quat()
    return -q if q[3] < 0 else q


def yaw_of(rotation: FloatArray) -> float:
    """Heading (rad) of a frame: the angle of its x axis projected on the XY plane.

    For a contact frame whose z axis is the surface normal this is the rotation
    about the world Z axis used by Eq. 3.1–3.2 (θ of a foot).
    """
    x_axis = rotation[:, 0]
    if abs(x_axis[0]) < 1e-12 and abs(x_axis[1]) < 1e-12:
        y_axis = rotation[:, 1]
        return math.atan2(-y_axis[0], y_axis[1])
    return math.atan2(x_axis[1], x_axis[0])


def wrap_angle(angle: float | FloatArray) -> float | FloatArray:
    """Wrap an angle (or array of angles) into ``[-π, π)``."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


def frame_from_normal_and_heading(normal: FloatArray, heading: float) -> FloatArray:
    """Contact frame with z = ``normal`` and x as close as possible to ``heading``.

    The x axis is the projection of ``(cos heading, sin heading, 0)`` onto the
    plane orthogonal to ``normal`` (Fig. 3.1 middle: a foot projected onto a
    tilted surface keeps its heading). For a vertical surface whose normal is
    parallel to the heading, the x axis falls back to world +Z projected.
    """
    nx, ny, nz = (float(v) for v in normal)
    scale = math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / scale, ny / scale, nz / scale
    dx, dy = math.cos(heading), math.sin(heading)
    along = dx * nx + dy * ny
    x0, x1, x2 = dx - nx * along, dy - ny * along, -nz * along
    length = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if length < 1e-6:
        x0, x1, x2 = -nx * nz, -ny * nz, 1.0 - nz * nz
        length = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 / length, x1 / length, x2 / length
    y0, y1, y2 = ny * x2 - nz * x1, nz * x0 - nx * x2, nx * x1 - ny * x0
    return np.array([[x0, y0, nx], [x1, y1, ny], [x2, y2, nz]])


def frame_from_normal_up(normal: FloatArray) -> FloatArray:
    """Palm contact frame: z = ``normal``, x pointing as much as possible along world +Z.

    Used for palms on walls, where "forward" has no meaning; for a horizontal
    surface the x axis is world +X projected.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    x_axis = Z_AXIS - n * float(Z_AXIS @ n)
    if np.linalg.norm(x_axis) < 1e-6:
        x_axis = np.array([1.0, 0.0, 0.0]) - n * n[0]
    x_axis /= np.linalg.norm(x_axis)
    return np.column_stack([x_axis, np.cross(n, x_axis), n])


def best_fit_plane(points: FloatArray) -> tuple[FloatArray, FloatArray, float]:
    """Least-squares plane through ``points`` (n×3).

    Returns
    -------
    centroid, unit normal (sign arbitrary), and the largest distance (m) of a
    point from the plane.
    """
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid)
    normal = vt[2]
    deviation = float(np.max(np.abs((points - centroid) @ normal)))
    return centroid, normal, deviation


def newell_normal(points: FloatArray) -> FloatArray:
    """Area-weighted normal of a polygon (Newell's method), right-hand rule, not normalised."""
    following = np.roll(points, -1, axis=0)
    return np.cross(points, following).sum(axis=0) / 2.0


def polygon_halfplanes(vertices_2d: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Half-plane form ``A p <= b`` of a counter-clockwise convex polygon (n×2).

    Each row of ``A`` is a unit outward edge normal, so ``A p - b`` is the signed
    distance (m) of ``p`` past each edge.

    Footprint-in-polygon (:meth:`clamber.model.types.Surface.inside_margin`)
    and footprint snapping (:func:`clamber.builtin.transition.snap_inside`)
    stay on these half-planes rather than shapely: both need the signed margin
    of each corner (``footprint_margin``, the most violated edge to slide
    across), which ``shapely.contains_xy`` does not give, and for the 10
    footprints of a typical expansion the NumPy margins took 8.4 µs against
    12.4 µs for ``contains_xy`` (docs/benchmarks.md).
    """
    edges = np.roll(vertices_2d, -1, axis=0) - vertices_2d
    outward = np.column_stack([edges[:, 1], -edges[:, 0]])
    outward /= np.linalg.norm(outward, axis=1, keepdims=True)
    offsets = np.einsum("ij,ij->i", outward, vertices_2d)
    return outward, offsets


def is_convex_ccw(vertices_2d: FloatArray, tolerance: float = 1e-9) -> bool:
    """Whether a 2-D polygon is strictly convex and counter-clockwise."""
    following = np.roll(vertices_2d, -1, axis=0)
    after = np.roll(vertices_2d, -2, axis=0)
    e1 = following - vertices_2d
    e2 = after - following
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return bool(np.all(cross > tolerance))


def rectangle_corners(size: tuple[float, float]) -> FloatArray:
    """Corners (4×3) of a centred ``size = (length_x, width_y)`` rectangle in its own frame, CCW."""
    hx, hy = size[0] / 2.0, size[1] / 2.0
    return np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])


def _shape(vertices: FloatArray) -> "shapely.Geometry":
    """The shapely geometry of a polygon given by its vertices: a polygon, or for 1 or 2 vertices a point or segment."""
    if len(vertices) >= 3:
        return shapely.Polygon(vertices)
    if len(vertices) == 2:
        return shapely.LineString(vertices)
    return shapely.Point(vertices[0])


def distances_to_convex_polygon(points: FloatArray, vertices: FloatArray) -> FloatArray:
    """Euclidean distances (m) from XY points to a polygon: clamber's one point-to-polygon distance.

    Parameters
    ----------
    points
        ``(n, 2)`` points, or ``(n, 3)`` whose XY is used (a single point may be given as ``(2,)``).
    vertices
        Vertices ``(k, 2)`` (m) in order, e.g. a static-equilibrium polygon
        (:func:`clamber.physics.statics.static_equilibrium_polygon`); a
        degenerate region of 1 or 2 vertices is that point or segment.

    Returns
    -------
    ndarray (n,)
        0 inside or on the boundary, the distance to the boundary outside,
        ``inf`` for an empty polygon.

    Notes
    -----
    shapely 2 (GEOS), vectorised over the points. Replayed on the 735 queries
    the balance test makes in 150 expansions on each of four scenes (4-vertex
    polygons, median 90 points) it took 45 µs per query against 59 µs for the
    NumPy broadcast over points × edges it replaced; it is slower only beyond
    ~150 points on a 4-vertex polygon (docs/benchmarks.md,
    ``benchmarks/bench_geometry.py``).
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))[:, :2]
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 2)
    if len(vertices) == 0:
        return np.full(len(points), math.inf)
    return shapely.distance(_shape(vertices), shapely.points(points))


def polygon_distance(polygon: FloatArray, point_xy: FloatArray) -> float:
    """Distance (m) from one XY point (or the XY of a 3-D one) to a polygon, see :func:`distances_to_convex_polygon`.

    12.6 µs for 8 vertices, against 6.5 µs for a plain-Python loop: kept on
    shapely so that clamber has one distance; its callers (the kinematics
    plugin's CoM test) run it once per IK solution, not per candidate.
    """
    vertices = np.asarray(polygon, dtype=float).reshape(-1, 2)
    if len(vertices) == 0:
        return math.inf
    return float(shapely.distance(_shape(vertices), shapely.Point(float(point_xy[0]), float(point_xy[1]))))
