"""Static equilibrium of multi-contact stances with the contact wrench cone.

Every contact is a rectangular footprint (``size = (lx, ly)`` in m, centred on
the contact position, in the contact frame whose z axis is the surface normal)
whose four corners each carry a linearised Coulomb friction cone: the inner
pyramid with ``edges`` generators ``n + μ (cos θ_k t_x + sin θ_k t_y)``,
``θ_k = 2πk / edges`` (for the default 4 edges: along ±x and ±y of the contact
frame). The contact wrench cone (CWC) is the conic hull of the wrenches
``[f; p × f]`` of those edge forces at the corners (Caron, Pham & Nakamura
2015, "Leveraging cone double description for multi-contact stability of
humanoids with applications to statics and dynamics", RSS).

Static equilibrium of a centre of mass (CoM) ``c`` of mass ``m`` under gravity
``g = (0, 0, -9.81)`` m/s²: the gravito-inertial wrench lies in the CWC, i.e.
there are corner forces ``f_i`` in their pyramids with

    Σ f_i = -m g = (0, 0, m·9.81)              (N)
    Σ p_i × f_i = c × (-m g) = m·9.81 (c_y, -c_x, 0)   (N·m, about the world origin)

Under gravity alone the set of feasible CoMs is a vertical prism whose XY
cross-section is a convex polygon independent of the CoM height and of the
mass — the *static-equilibrium polygon* (Bretl & Lall 2008, "Testing static
equilibrium for legged robots", IEEE T-RO 24(4)), computed here by their
iterative projection (support-function linear programs).

The dissertation (Ch. III §3.3) applies this check at the two critical
configurations of a transition, where the support is the stance minus the
moving end effector (:attr:`clamber.model.types.Transition.support`).

All positions are world-frame metres; forces are normalised by ``m·9.81``
internally, so the results do not depend on ``mass`` (kept for clarity).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog, nnls
from scipy.spatial import ConvexHull, QhullError

from clamber.model.geometry import FloatArray, is_convex_ccw, polygon_distance, rectangle_corners
from clamber.physics.certificates import separated, tipping_terms, vertical_support

if TYPE_CHECKING:
    from clamber.model.robot import RobotModel
    from clamber.model.types import Environment, Stance

GRAVITY = 9.81
"""Magnitude of gravity (m/s²); gravity is ``(0, 0, -GRAVITY)``."""

_E3 = np.array([0.0, 0.0, 1.0])
_W_UNIT = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
_EMPTY = np.zeros((0, 2))
_COLLINEAR = 1e-7   # m: LP support points this close to a hull edge are merged into it

__all__ = [
    "GRAVITY",
    "SupportPolygons",
    "ContactPatch",
    "contact_patch",
    "wrench_generators",
    "static_equilibrium_polygon",
    "is_static_equilibrium",
    "polygon_distance",
]


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product of 3-vectors stored along axis 0 (``np.cross`` costs ~20 µs of overhead)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _edge_directions(normal: FloatArray, tangent: FloatArray, friction: float, edges: int) -> FloatArray:
    """Unit edge directions (3×edges) of the inner friction pyramid, world frame."""
    bitangent = _cross(normal, tangent)
    if edges == 4:
        cos = np.array([1.0, 0.0, -1.0, 0.0])
        sin = np.array([0.0, 1.0, 0.0, -1.0])
    else:
        theta = 2.0 * math.pi * np.arange(edges) / edges
        cos, sin = np.cos(theta), np.sin(theta)
    dirs = normal[:, None] + friction * (tangent[:, None] * cos + bitangent[:, None] * sin)
    return dirs / np.linalg.norm(dirs, axis=0)


def _patch_wrenches(corners: FloatArray, directions: FloatArray) -> FloatArray:
    """Wrenches (6 × corners·edges) ``[f; p × f]`` of unit edge forces at each corner."""
    n_corners, n_edges = len(corners), directions.shape[1]
    forces = np.tile(directions, n_corners)                      # corner-major columns
    points = np.repeat(corners.T, n_edges, axis=1)
    return np.vstack([forces, _cross(points, forces)])


@dataclass(frozen=True, eq=False)
class ContactPatch:
    """A rectangular contact footprint with a friction pyramid at each corner.

    Attributes
    ----------
    corners
        World positions (4×3, m) of the footprint corners, counter-clockwise
        about ``normal``. The friction pyramid's first tangent axis is the
        direction ``corners[1] → corners[0]`` (the contact x axis for patches
        built by :func:`contact_patch`) unless ``tangent`` is given.
    normal
        Unit surface normal (3,), pointing out of the surface into free space.
    friction
        Coulomb coefficient μ (> 0) of the linearised cone.
    tangent
        Optional first axis of the friction pyramid (projected onto the
        surface plane and normalised); by default the direction
        ``corners[1] → corners[0]``. Another library's pyramid orientation can
        be reproduced with it.
    centroid
        Mean of the corners (m), derived.
    corner_points
        The corners' XY (m) as plain floats, derived.
    tipping_terms
        Per-axis terms of the 4-edge wrench generators (:func:`clamber.physics.certificates.tipping_terms`),
        derived, for :func:`clamber.physics.certificates.separated`.
    holds_vertical
        Whether the world vertical lies strictly inside the 4-edge pyramid
        (``|e_z·t| + |e_z·b| < μ e_z·n``), derived: a vertical force at the
        corners is admissible (:func:`clamber.physics.certificates.vertical_support`).

    Notes
    -----
    Compared by identity (``eq=False``) and therefore hashable: a caller may
    key a cache of :func:`static_equilibrium_polygon` on tuples of patches.
    The 4-edge wrench generators are computed once, at construction.
    """

    corners: FloatArray
    normal: FloatArray
    friction: float
    tangent: FloatArray | None = field(default=None, repr=False)
    centroid: FloatArray = field(init=False, repr=False)
    corner_points: tuple[tuple[float, float], ...] = field(init=False, repr=False)
    tipping_terms: FloatArray | None = field(init=False, repr=False)
    holds_vertical: bool = field(init=False, repr=False)
    _wrenches: FloatArray = field(init=False, repr=False)
    _directions: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        corners = np.array(self.corners, dtype=float)
        normal = np.array(self.normal, dtype=float).reshape(3)
        if corners.ndim != 2 or corners.shape[1] != 3 or len(corners) < 1:
            raise ValueError(f"corners must be (k, 3), got {corners.shape}")
        norm = math.sqrt(float(normal @ normal))
        if not norm > 1e-12:
            raise ValueError("normal must be non-zero")
        normal /= norm
        friction = float(self.friction)
        if not friction > 0.0 or not math.isfinite(friction):
            raise ValueError(f"friction must be positive and finite, got {self.friction}")
        if self.tangent is not None:
            tangent = np.array(self.tangent, dtype=float).reshape(3)
        elif len(corners) > 1:
            tangent = corners[0] - corners[1]
        else:
            tangent = np.zeros(3)
        tangent -= normal * float(tangent @ normal)
        if float(tangent @ tangent) < 1e-18:             # degenerate footprint: any tangent
            tangent = _cross(normal, np.array([1.0, 0.0, 0.0]))
            if float(tangent @ tangent) < 1e-12:
                tangent = _cross(normal, np.array([0.0, 1.0, 0.0]))
        tangent /= math.sqrt(float(tangent @ tangent))
        centroid = corners.mean(axis=0)
        centroid.setflags(write=False)
        object.__setattr__(self, "centroid", centroid)
        corners.setflags(write=False)
        normal.setflags(write=False)
        tangent.setflags(write=False)
        directions = _edge_directions(normal, tangent, friction, 4)
        wrenches = _patch_wrenches(corners, directions)
        directions.setflags(write=False)
        wrenches.setflags(write=False)
        object.__setattr__(self, "corners", corners)
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "friction", friction)
        object.__setattr__(self, "tangent", tangent)
        object.__setattr__(self, "_directions", directions)
        object.__setattr__(self, "_wrenches", wrenches)
        object.__setattr__(self, "tipping_terms", tipping_terms(wrenches))
        object.__setattr__(self, "corner_points", tuple((float(x), float(y)) for x, y in corners[:, :2]))
        bitangent = _cross(normal, tangent)
        object.__setattr__(self, "holds_vertical",
                           bool(abs(tangent[2]) + abs(bitangent[2]) < friction * normal[2] - 1e-12))

    def edge_directions(self, edges: int = 4) -> FloatArray:
        """Unit generators (3×edges) of this patch's inner friction pyramid, world frame."""
        if edges == 4:
            return self._directions
        return _edge_directions(self.normal, self.tangent, self.friction, edges)


def contact_patch(position: FloatArray, rotation: FloatArray, size: tuple[float, float],
                  friction: float) -> ContactPatch:
    """Contact patch of a rectangular end effector at a contact pose.

    Parameters
    ----------
    position
        Contact frame origin (3,), world frame (m): the footprint centre.
    rotation
        ``R_world_contact`` (3×3); its z column is the surface normal.
    size
        Footprint ``(lx, ly)`` (m) along the contact frame's x and y axes.
    friction
        Coulomb coefficient μ.

    Returns
    -------
    ContactPatch
        Corners counter-clockwise about the normal, friction pyramid edges
        along the contact frame's ±x and ±y axes.
    """
    rotation = np.asarray(rotation, dtype=float)
    corners = np.asarray(position, dtype=float) + rectangle_corners(size) @ rotation.T
    return ContactPatch(corners, rotation[:, 2], friction)


def wrench_generators(patches: Sequence[ContactPatch], edges: int = 4) -> FloatArray:
    """Span of the contact wrench cone (Caron, Pham & Nakamura 2015).

    Parameters
    ----------
    patches
        The contacts.
    edges
        Generators per friction pyramid (4: the pyramid along the contact axes).

    Returns
    -------
    ndarray (6, corners·edges·len(patches))
        Columns ``[f; p × f]``: a unit edge force f (dimensionless direction)
        at a corner p (m) and its torque (m) about the world origin. The CWC
        is ``{G λ : λ ≥ 0}`` with ``G`` this matrix (wrench in N and N·m
        when λ is in N).
    """
    if not patches:
        return np.zeros((6, 0))
    if edges == 4:
        return np.concatenate([p._wrenches for p in patches], axis=1)
    return np.hstack([_patch_wrenches(p.corners, p.edge_directions(edges)) for p in patches])


def _nnls_residual(a: FloatArray, b: FloatArray) -> float:
    """Residual ``min ‖A λ - b‖, λ ≥ 0`` (:func:`scipy.optimize.nnls`; RuntimeError at its iteration limit).

    The public function, not scipy's private compiled kernel behind it: the
    kernel saves 3.5 µs per call (measured 2.3 against 5.8 µs for the 3×8
    vertical-in-cone test, 14 against 18 µs for a 6×32 wrench; docs/benchmarks.md),
    i.e. about 10 µs per newly computed support polygon, whose own cost is
    tens of µs (coplanar feet) to milliseconds (the support LPs).
    """
    return float(nnls(a, b)[1])


def _shift(generators: FloatArray, ref: FloatArray) -> FloatArray:
    """Generators with torques taken about ``ref`` instead of the origin: τ - r × f."""
    rx, ry, rz = float(ref[0]), float(ref[1]), float(ref[2])
    transform = np.array([
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, rz, -ry, 1.0, 0.0, 0.0],
        [-rz, 0.0, rx, 0.0, 1.0, 0.0],
        [ry, -rx, 0.0, 0.0, 0.0, 1.0],
    ])
    return transform @ generators


def _check_mass(mass: float) -> None:
    if not mass > 0.0:
        raise ValueError(f"mass must be positive, got {mass}")


def is_static_equilibrium(patches: Sequence[ContactPatch], com: FloatArray, mass: float = 1.0,
                          tolerance: float = 1e-6) -> bool:
    """Whether a CoM is in static equilibrium on the contacts (exact for the linearised cones).

    Tests whether the gravito-inertial wrench lies in the CWC (Caron et al.
    2015) by non-negative least squares on the generators: the NNLS residual
    is the distance from the wrench to the cone, 0 iff feasible. Torques are
    taken about the point ``(c_x, c_y, z̄)`` (``z̄`` the first patch's height) and
    the wrench is normalised to unit weight, so the wrench is ``[0,0,1,0,0,0]``,
    the test is translation invariant. The residual is 0 inside; outside, for
    CoMs within a few centimetres of the static-equilibrium polygon, it is
    close to (measured: 0.9–1.0 times) the CoM's distance (m) from it, so the
    default tolerance means about a micrometre.

    Two exact certificates (:mod:`clamber.physics.certificates`) come first and
    settle most CoMs without the NNLS: vertical corner forces on the contacts
    whose pyramid holds the vertical (feasible), and a tipping hyperplane
    keeping the wrench more than ten tolerances from the cone (infeasible).
    On the 10,000 stances of ``benchmarks/bench_statics.py`` they decide 58.7 %
    (44.2 % feasible, 14.6 % infeasible), with the NNLS's verdict on every one.

    Parameters
    ----------
    patches
        The supporting contacts (in the planner: the stance minus the moving
        end effector, dissertation Ch. III §3.3).
    com
        CoM position (3,) or its XY (2,), world frame (m); the height does
        not matter under gravity alone.
    mass
        Robot mass (kg); equilibrium does not depend on it.
    tolerance
        Largest NNLS residual (normalised wrench units) accepted as feasible.

    Returns
    -------
    bool
    """
    _check_mass(mass)
    if not patches:
        return False
    com = np.asarray(com, dtype=float)
    if not (math.isfinite(com[0]) and math.isfinite(com[1])):
        raise ValueError(f"com must be finite, got {com}")
    if vertical_support(patches, com):
        return True
    height = float(patches[0].centroid[2])
    if separated(patches, com, height, 10.0 * tolerance):
        return False
    shifted = _shift(wrench_generators(patches), (com[0], com[1], height))
    try:
        residual = _nnls_residual(shifted, _W_UNIT)
    except RuntimeError:                                  # iteration limit: fall back to an LP
        return _lp_feasible(shifted, _W_UNIT)
    return bool(residual <= tolerance)


def _lp_feasible(generators: FloatArray, wrench: FloatArray) -> bool:
    """Exact LP feasibility of ``G λ = w, λ ≥ 0`` (HiGHS)."""
    result = linprog(np.zeros(generators.shape[1]), A_eq=generators, b_eq=wrench,
                     bounds=(0, None), method="highs")
    return bool(result.status == 0)


# --------------------------------------------------------------------------------------------
# Static-equilibrium polygon (Bretl & Lall 2008)
# --------------------------------------------------------------------------------------------

def _vertical_in_cone(directions: FloatArray, tolerance: float = 1e-9) -> bool:
    """Whether world +Z lies in the conic hull of the given directions (3×k)."""
    return bool(_nnls_residual(np.ascontiguousarray(directions), _E3) <= tolerance)


def _coplanar(patches: Sequence[ContactPatch], tolerance: float = 1e-9) -> bool:
    normal = patches[0].normal
    origin = patches[0].corners[0]
    for patch in patches:
        if np.linalg.norm(patch.normal - normal) > tolerance:
            return False
        if np.max(np.abs((patch.corners - origin) @ normal)) > tolerance:
            return False
    return True


def _drop_collinear(vertices: FloatArray, tolerance: float) -> FloatArray:
    """Remove CCW polygon vertices closer than ``tolerance`` (m) to the chord of their neighbours."""
    vertices = list(vertices)
    changed = True
    while changed and len(vertices) > 3:
        changed = False
        for i in range(len(vertices)):
            prev, here, nxt = vertices[i - 1], vertices[i], vertices[(i + 1) % len(vertices)]
            chord = nxt - prev
            length = math.hypot(chord[0], chord[1])
            # a convex CCW vertex lies to the right of its neighbours' chord
            offset = chord[1] * (here[0] - prev[0]) - chord[0] * (here[1] - prev[1])
            if length < 1e-15 or offset <= tolerance * length:
                del vertices[i]
                changed = True
                break
    return np.array(vertices)


def _hull_ccw(points: FloatArray, tolerance: float = 0.0) -> FloatArray:
    """Convex hull (CCW, k×2) of 2-D points; degenerate sets give their 1 or 2 extreme points.

    Vertices within ``tolerance`` (m) of the chord of their neighbours are dropped.
    """
    try:
        hull = ConvexHull(points)
        vertices = points[hull.vertices].copy()
        return _drop_collinear(vertices, tolerance) if tolerance > 0.0 else vertices
    except (QhullError, ValueError):
        unique = np.unique(np.round(points, 12), axis=0)
        if len(unique) <= 1:
            return unique[:1].copy()
        spread = unique - unique.mean(axis=0)
        axis = np.linalg.svd(spread, full_matrices=False)[2][0]
        proj = spread @ axis
        ends = unique[[int(np.argmin(proj)), int(np.argmax(proj))]]
        return ends if np.linalg.norm(ends[1] - ends[0]) > 1e-12 else ends[:1].copy()


class _ClarabelSupport:
    """Support-function LP ``max d·c  s.t.  G λ = w(c), λ ≥ 0, |c| ≤ box`` (Clarabel)."""

    def __init__(self, generators: FloatArray, box: float) -> None:
        import clarabel

        k = generators.shape[1]
        n = k + 2
        rows = 6 + k + 4
        # A (rows × n) in CSC, built directly: scipy.sparse stacking costs ~1 ms.
        # Rows 0–5: G λ + coupling c = w (zero cone); rows 6..6+k: -λ ≤ 0;
        # last 4: c_x ≤ box, c_y ≤ box, -c_x ≤ box, -c_y ≤ box.
        # Coupling: τ_x = c_y → G λ - c_y = 0; τ_y = -c_x → G λ + c_x = 0.
        lam_rows = np.vstack([np.tile(np.arange(6)[:, None], (1, k)), 6 + np.arange(k)[None, :]])
        lam_data = np.vstack([generators, -np.ones((1, k))])
        indices = np.concatenate([lam_rows.T.ravel(), [4, 6 + k, 8 + k], [3, 7 + k, 9 + k]])
        data = np.concatenate([lam_data.T.ravel(), [1.0, 1.0, -1.0], [-1.0, 1.0, -1.0]])
        indptr = np.concatenate([np.arange(k + 1) * 7, [7 * k + 3, 7 * k + 6]])
        a = sp.csc_matrix((data, indices.astype(np.int64), indptr.astype(np.int64)), shape=(rows, n))
        b = np.concatenate([_W_UNIT, np.zeros(k), np.full(4, box)])
        p = sp.csc_matrix((np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(n + 1, dtype=np.int64)),
                          shape=(n, n))
        self.q = np.zeros(n)
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False
        # Iterative refinement roughly doubles the time of these tiny solves and
        # changes the support points by ~1e-10 m.
        settings.iterative_refinement_enable = False
        self._clarabel = clarabel
        self.solver = clarabel.DefaultSolver(p, self.q, a, b,
                                             [clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(k + 4)],
                                             settings)
        self.solves = 0
        self._generators, self._box = generators, box
        self._fallback: _HighsSupport | None = None

    def __call__(self, direction: FloatArray) -> FloatArray | None:
        self.q[-2:] = -direction
        self.solver.update(q=self.q)
        solution = self.solver.solve()
        self.solves += 1
        status = solution.status
        statuses = self._clarabel.SolverStatus
        if status in (statuses.Solved, statuses.AlmostSolved):
            return np.array(solution.x[-2:])
        if status in (statuses.PrimalInfeasible, statuses.AlmostPrimalInfeasible):
            return None
        # Numerical trouble (max iterations, insufficient progress): ask HiGHS instead.
        if self._fallback is None:
            self._fallback = _HighsSupport(self._generators, self._box)
        return self._fallback(direction)


class _HighsSupport:
    """The same support LP with scipy's HiGHS (for comparison)."""

    def __init__(self, generators: FloatArray, box: float) -> None:
        k = generators.shape[1]
        coupling = np.zeros((6, 2))
        coupling[3, 1] = -1.0
        coupling[4, 0] = 1.0
        self.a_eq = np.hstack([generators, coupling])
        self.bounds = [(0, None)] * k + [(-box, box)] * 2
        self.c = np.zeros(k + 2)
        self.solves = 0

    def __call__(self, direction: FloatArray) -> FloatArray | None:
        self.c[-2:] = -direction
        result = linprog(self.c, A_eq=self.a_eq, b_eq=_W_UNIT, bounds=self.bounds, method="highs")
        self.solves += 1
        return None if result.status != 0 else np.array(result.x[-2:])


def _edge_gap(ti: float, pi: FloatArray, tj: float, pj: FloatArray) -> tuple[float, float]:
    """Gap (m) between the inner edge ``p_i p_j`` and the outer vertex, and the refining direction.

    ``ti < tj`` are the support directions' angles (``tj - ti ≤ π/2``); the
    outer vertex is the intersection of the support lines ``d_i·x = d_i·p_i``
    and ``d_j·x = d_j·p_j``.
    """
    ci, si, cj, sj = math.cos(ti), math.sin(ti), math.cos(tj), math.sin(tj)
    det = ci * sj - si * cj                                  # sin(tj - ti) > 0
    if det < 1e-12:
        return 0.0, ti
    hi, hj = ci * pi[0] + si * pi[1], cj * pj[0] + sj * pj[1]
    ox, oy = (hi * sj - hj * si) / det, (ci * hj - cj * hi) / det
    ex, ey = pj[0] - pi[0], pj[1] - pi[1]
    length = math.hypot(ex, ey)
    if length > 1e-12:
        nx, ny = ey / length, -ex / length                   # outward normal of a CCW edge
        gap = nx * (ox - pi[0]) + ny * (oy - pi[1])
        t_new = math.atan2(ny, nx)
        t_new += 2.0 * math.pi * math.ceil((ti - t_new) / (2.0 * math.pi))
        if not ti + 1e-9 < t_new < tj - 1e-9:
            t_new = 0.5 * (ti + tj)
    else:
        gap = math.hypot(ox - pi[0], oy - pi[1])
        t_new = 0.5 * (ti + tj)
    return gap, t_new


def _iterative_projection(support, tolerance: float, max_solves: int) -> FloatArray | None:
    """Bretl & Lall's iterative projection of the feasible CoM set onto XY.

    Keeps support points ``p_i`` for directions ``θ_i`` (sorted). The inner
    approximation is their convex hull; the outer one the intersection of the
    support half-planes. Refines the edge whose outer vertex lies farthest from
    it (along its outward normal) until every such gap is below ``tolerance``.
    Returns the support points, or None if the LP is infeasible.
    """
    angles: list[float] = [0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi]
    points: list[FloatArray] = []
    for theta in angles:
        p = support(np.array([math.cos(theta), math.sin(theta)]))
        if p is None:
            return None
        points.append(p)

    def edge(i: int) -> tuple[float, float]:
        j = (i + 1) % len(angles)
        tj = angles[j] + (2.0 * math.pi if j == 0 else 0.0)
        return _edge_gap(angles[i], points[i], tj, points[j])

    edges = [edge(i) for i in range(4)]
    while support.solves < max_solves:
        i = max(range(len(edges)), key=lambda k: edges[k][0])
        gap, theta = edges[i]
        if gap <= tolerance:
            break
        p = support(np.array([math.cos(theta), math.sin(theta)]))
        if p is None:                                     # numerical failure: leave this edge
            edges[i] = (0.0, theta)
            continue
        angles.insert(i + 1, theta % (2.0 * math.pi))
        points.insert(i + 1, p)
        edges[i] = edge(i)
        edges.insert(i + 1, edge(i + 1))
    else:
        gap = max(g for g, _ in edges)
        if gap > tolerance:
            warnings.warn(f"static_equilibrium_polygon: {max_solves} LPs left a gap of {gap:.2e} m "
                          f"(> tolerance {tolerance:.1e} m)", RuntimeWarning, stacklevel=3)
    return np.array(points)


def static_equilibrium_polygon(patches: Sequence[ContactPatch], mass: float = 1.0, *,
                               tolerance: float = 1e-5, box: float = 10.0,
                               solver: str = "clarabel", max_solves: int = 200, edges: int = 4) -> FloatArray:
    """XY static-equilibrium polygon of a set of contacts (Bretl & Lall 2008).

    The set of CoM positions in static equilibrium under gravity is a vertical
    prism; this is its cross-section. A pure function of the patches'
    geometry and friction (independent of ``mass``), so callers may cache it.

    Parameters
    ----------
    patches
        The supporting contacts.
    mass
        Robot mass (kg); the polygon does not depend on it.
    tolerance
        Largest distance (m) between the returned inner polygon and the outer
        approximation (general case only; the special cases are exact).
    box
        Half-width (m) of the square, centred on the mean corner position, in
        which the CoM is sought. Regions that are unbounded in the model —
        contacts able to squeeze (palms on opposite walls, feet on facing
        slopes: the cones have no force limits) — are clipped to it.
    solver
        ``"clarabel"`` (default, faster) or ``"highs"`` for the support LPs.
    max_solves
        Cap on the support LPs in the general case.
    edges
        Generators per friction pyramid (4, the default: the inner pyramid along the contact axes; more
        edges approach the Coulomb cone from inside, see :func:`wrench_generators`).

    Returns
    -------
    ndarray (k, 2)
        Counter-clockwise vertices (m); ``(0, 2)`` if no CoM is in equilibrium.
        In the general case this is the inner approximation: every returned
        point is feasible (to LP accuracy) and every feasible point is within
        ``tolerance`` of it (a ``RuntimeWarning`` says when ``max_solves`` LPs
        were not enough). A degenerate (zero-area) region has 1 or 2 rows.

    Notes
    -----
    Exact special cases: coplanar contacts whose pyramids all contain the
    vertical give the convex hull of the corners' XY (a vertical corner force
    distribution realises every point of it, and no other CoM is possible as
    tangential forces in the contact plane yield no torque about the plane's
    tangent axes at the centre of pressure); contacts whose pyramids together
    cannot produce a vertical force give the empty set. Otherwise the
    iterative projection solves ``max d·c s.t. G λ = w(c), λ ≥ 0`` with
    ``w(c) = [0, 0, 1, c_y, -c_x, 0]`` (per unit weight; torques about the
    mean corner position).
    """
    _check_mass(mass)
    if not patches:
        return _EMPTY.copy()
    directions = [p.edge_directions(edges) for p in patches]
    if not _vertical_in_cone(np.hstack(directions)):
        return _EMPTY.copy()
    corners = np.vstack([p.corners for p in patches])
    if _coplanar(patches) and all(_vertical_in_cone(d) for d in directions):
        if len(patches) == 1 and is_convex_ccw(corners[:, :2]):
            return corners[:, :2].copy()         # one footprint seen from above: its own hull, no Qhull
        return _hull_ccw(corners[:, :2])
    ref = corners.mean(axis=0)
    generators = _shift(wrench_generators(patches, edges), ref)
    if solver == "clarabel":
        support = _ClarabelSupport(generators, box)
    elif solver == "highs":
        support = _HighsSupport(generators, box)
    else:
        raise ValueError(f"unknown solver {solver!r}")
    points = _iterative_projection(support, tolerance, max_solves)
    if points is None:
        return _EMPTY.copy()
    return _hull_ccw(points, _COLLINEAR) + ref[:2]


class SupportPolygons:
    """Static-equilibrium polygons of contact sets in one environment, cached by stance.

    One instance per planning problem (:attr:`clamber.interfaces.PlanningContext.support_polygons`)
    is shared by every strategy that needs the support region, so the quasi-static and the
    whole-body checkers agree on it and compute each polygon once. ``edges`` is the friction
    pyramid's generator count (:func:`static_equilibrium_polygon`).
    """

    def __init__(self, environment: "Environment", robot: "RobotModel", capacity: int = 200_000,
                 edges: int = 4) -> None:
        self.surfaces = environment.surfaces
        self.robot = robot
        self.capacity = capacity
        self.edges = edges
        self._cache: dict[object, FloatArray] = {}

    def __call__(self, support: "Stance") -> FloatArray:
        """CCW polygon (k×2) of ``support`` (empty when it cannot balance), see :func:`static_equilibrium_polygon`."""
        key = support.key()
        polygon = self._cache.get(key)
        if polygon is None:
            patches = [contact_patch(c.position, c.rotation, self.robot.end_effectors[c.end_effector].size,
                                     self.surfaces[c.surface].friction) for c in support]
            polygon = static_equilibrium_polygon(patches, self.robot.mass, edges=self.edges)
            if len(self._cache) >= self.capacity:
                self._cache.clear()
            self._cache[key] = polygon
        return polygon
