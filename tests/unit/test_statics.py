"""Unit tests of clamber.physics.statics: contact wrench cone and static-equilibrium polygon."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from clamber.model.geometry import (
    frame_from_normal_and_heading,
    frame_from_normal_up,
    is_convex_ccw,
    polygon_halfplanes,
)
from clamber.physics.statics import (
    ContactPatch,
    contact_patch,
    is_static_equilibrium,
    polygon_distance,
    static_equilibrium_polygon,
    wrench_generators,
)

FOOT = (0.22, 0.12)
PALM = (0.10, 0.08)
MASS = 60.0


# ------------------------------------------------------------------ helpers

def polygon_area(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def signed_distance(polygon: np.ndarray, point: np.ndarray) -> float:
    """Positive outside (Euclidean distance), negative inside (depth below the nearest edge)."""
    if len(polygon) < 3:
        return polygon_distance(polygon, point)
    a, b = polygon_halfplanes(polygon)
    depth = float(np.max(a @ point - b))
    return polygon_distance(polygon, point) if depth > 0 else depth


def tilted_normal(tilt: float, azimuth: float) -> np.ndarray:
    return np.array([math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)])


def random_contacts(rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, tuple[float, float], float]]:
    """Random stance: 2 feet on tilted (≤ 25°) patches near the ground, 0–2 palms near shoulder height.

    Returns ``(position, rotation, size, friction)`` per contact.
    """
    heading = rng.uniform(-math.pi, math.pi)
    base = np.append(rng.uniform(-2.0, 2.0, 2), rng.uniform(-0.5, 0.5))
    rot = Rotation.from_euler("z", heading).as_matrix()
    contacts = []
    for side in (1.0, -1.0):
        local = np.array([rng.uniform(-0.15, 0.15), side * rng.uniform(0.08, 0.2), rng.uniform(-0.1, 0.1)])
        normal = tilted_normal(math.radians(rng.uniform(0.0, 25.0)), rng.uniform(-math.pi, math.pi))
        rotation = frame_from_normal_and_heading(normal, heading + rng.uniform(-0.4, 0.4))
        contacts.append((base + rot @ local, rotation, FOOT, rng.uniform(0.3, 1.0)))
    for side in rng.permutation([1.0, -1.0])[: rng.integers(0, 3)]:
        local = np.array([rng.uniform(-0.1, 0.6), side * rng.uniform(0.2, 0.6), rng.uniform(1.0, 1.5)])
        if rng.random() < 0.6:                      # a wall facing the robot
            azimuth = math.atan2(-local[1], -local[0]) + heading + rng.uniform(-0.5, 0.5)
            elevation = rng.uniform(-0.3, 0.3)
            normal = np.array([math.cos(elevation) * math.cos(azimuth),
                               math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])
        else:                                       # a tilted surface (table, rail top)
            normal = tilted_normal(math.radians(rng.uniform(0.0, 60.0)), rng.uniform(-math.pi, math.pi))
        contacts.append((base + rot @ local, frame_from_normal_up(normal), PALM, rng.uniform(0.3, 1.0)))
    return contacts


def random_com(rng: np.random.Generator, contacts) -> np.ndarray:
    feet = np.mean([c[0][:2] for c in contacts[:2]], axis=0)
    return feet + rng.normal(0.0, 0.15, 2)


def patches_of(contacts) -> list[ContactPatch]:
    return [contact_patch(p, r, s, mu) for p, r, s, mu in contacts]


def exact_lp_feasible(contacts, com_xy: np.ndarray, mass: float = MASS) -> bool:
    """Independent exact test: forces at the corners of each rectangle, in its 4-edge pyramid,
    built straight from the contact pose (not from clamber.physics.statics), checked by an LP."""
    blocks = []
    for position, rotation, (lx, ly), mu in contacts:
        edges = np.array([(mu, 0, 1), (0, mu, 1), (-mu, 0, 1), (0, -mu, 1)], dtype=float) @ rotation.T
        local = np.array([(lx / 2, ly / 2, 0), (-lx / 2, ly / 2, 0), (-lx / 2, -ly / 2, 0), (lx / 2, -ly / 2, 0)])
        corners = position + local @ rotation.T
        forces = np.tile(edges, (4, 1))                      # corner-major, 16 × 3
        torques = np.cross(np.repeat(corners, 4, axis=0), forces)
        blocks.append(np.hstack([forces, torques]))
    a_eq = np.vstack(blocks).T
    weight = mass * 9.81
    b_eq = np.array([0.0, 0.0, weight, weight * com_xy[1], -weight * com_xy[0], 0.0])
    result = linprog(np.zeros(a_eq.shape[1]), A_eq=a_eq, b_eq=b_eq, bounds=(0, None), method="highs")
    assert result.status in (0, 2), result.message
    return result.status == 0


def flat_foot(x: float, y: float, yaw: float = 0.0, z: float = 0.0, mu: float = 0.7) -> ContactPatch:
    return contact_patch([x, y, z], Rotation.from_euler("z", yaw).as_matrix(), FOOT, mu)


def sloped_foot(tilt_deg: float, mu: float, yaw: float = 0.0) -> ContactPatch:
    """A foot on a slope rising along +x (normal tilted towards -x), its x axis at ``yaw`` from the slope."""
    normal = tilted_normal(math.radians(tilt_deg), math.pi)
    return contact_patch([0.3, -0.2, 0.1], frame_from_normal_and_heading(normal, yaw), FOOT, mu)


# ------------------------------------------------------------------ patches and generators

def test_contact_patch_corners_and_normal():
    rotation = Rotation.from_euler("xyz", [0.2, -0.3, 1.0]).as_matrix()
    patch = contact_patch([1.0, 2.0, 3.0], rotation, (0.2, 0.1), 0.6)
    assert patch.corners.shape == (4, 3)
    np.testing.assert_allclose(patch.corners.mean(axis=0), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(patch.normal, rotation[:, 2])
    np.testing.assert_allclose((patch.corners - [1.0, 2.0, 3.0]) @ rotation[:, 2], 0.0, atol=1e-12)
    local = (patch.corners - [1.0, 2.0, 3.0]) @ rotation
    np.testing.assert_allclose(local[:, :2], [[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]], atol=1e-12)
    np.testing.assert_allclose(patch.tangent, rotation[:, 0], atol=1e-12)
    assert patch.friction == 0.6
    with pytest.raises(ValueError):
        ContactPatch(patch.corners, patch.normal, 0.0)


def test_wrench_generators_columns():
    patches = [flat_foot(0.0, 0.1), sloped_foot(10.0, 0.5)]
    g = wrench_generators(patches)
    assert g.shape == (6, 2 * 16)
    np.testing.assert_allclose(np.linalg.norm(g[:3], axis=0), 1.0)
    for k in range(g.shape[1]):
        patch = patches[k // 16]
        corner = patch.corners[(k % 16) // 4]
        np.testing.assert_allclose(g[3:, k], np.cross(corner, g[:3, k]), atol=1e-12)
        cos_angle = float(g[:3, k] @ patch.normal)
        assert cos_angle == pytest.approx(1.0 / math.sqrt(1.0 + patch.friction ** 2))
    assert wrench_generators(patches, edges=6).shape == (6, 2 * 24)
    assert wrench_generators([]).shape == (6, 0)


# ------------------------------------------------------------------ polygon: exact special cases

def test_two_flat_feet_is_convex_hull_of_corners():
    patches = [flat_foot(0.0, 0.12, 0.2), flat_foot(0.15, -0.1, -0.3)]
    polygon = static_equilibrium_polygon(patches, MASS)
    corners = np.vstack([p.corners[:, :2] for p in patches])
    hull = corners[ConvexHull(corners).vertices]
    assert is_convex_ccw(polygon)
    assert polygon_area(polygon) == pytest.approx(polygon_area(hull), rel=1e-12)
    assert sorted(map(tuple, np.round(polygon, 12))) == sorted(map(tuple, np.round(hull, 12)))


def test_single_foot_on_gentle_slope_is_projected_footprint():
    patch = sloped_foot(10.0, 0.5)
    polygon = static_equilibrium_polygon([patch], MASS)
    assert polygon.shape == (4, 2)
    assert is_convex_ccw(polygon)
    assert sorted(map(tuple, np.round(polygon, 12))) == sorted(map(tuple, np.round(patch.corners[:, :2], 12)))
    # The footprint is foreshortened along the slope.
    assert polygon_area(polygon) == pytest.approx(FOOT[0] * FOOT[1] * math.cos(math.radians(10.0)))


def test_single_foot_on_steep_slope_is_empty():
    polygon = static_equilibrium_polygon([sloped_foot(40.0, 0.5)], MASS)
    assert polygon.shape == (0, 2)
    assert not is_static_equilibrium([sloped_foot(40.0, 0.5)], np.array([0.3, -0.2]), MASS)


def test_single_foot_pyramid_threshold_is_exact():
    # Pyramid edges along the contact axes: slope along an axis holds up to atan(μ) ...
    mu = 0.5
    limit = math.degrees(math.atan(mu))
    assert len(static_equilibrium_polygon([sloped_foot(limit - 0.01, mu)])) == 4
    assert len(static_equilibrium_polygon([sloped_foot(limit + 0.01, mu)])) == 0
    # ... but with the foot turned 45° on the slope the inner pyramid only holds up to atan(μ/√2).
    diagonal = math.degrees(math.atan(mu / math.sqrt(2.0)))
    assert len(static_equilibrium_polygon([sloped_foot(diagonal - 0.01, mu, yaw=math.pi / 4)])) == 4
    assert len(static_equilibrium_polygon([sloped_foot(diagonal + 0.01, mu, yaw=math.pi / 4)])) == 0


def test_empty_and_degenerate_supports():
    assert static_equilibrium_polygon([]).shape == (0, 2)
    assert not is_static_equilibrium([], np.zeros(3))
    palm = contact_patch([0.5, 0.0, 1.2], frame_from_normal_up(np.array([-1.0, 0.0, 0.0])), PALM, 0.6)
    assert static_equilibrium_polygon([palm]).shape == (0, 2)       # a wall alone cannot hold the weight
    assert polygon_distance(np.zeros((0, 2)), [0.0, 0.0]) == math.inf


# ------------------------------------------------------------------ polygon: general case

def test_foot_and_wall_palm_extends_towards_wall():
    foot = flat_foot(0.0, 0.0, mu=0.7)
    palm = contact_patch([0.5, 0.0, 1.2], frame_from_normal_up(np.array([-1.0, 0.0, 0.0])), PALM, 0.7)
    alone = static_equilibrium_polygon([foot], MASS)
    both = static_equilibrium_polygon([foot, palm], MASS)
    assert is_convex_ccw(both, tolerance=-1e-12)
    for vertex in alone:                                 # contains the foot's polygon
        assert polygon_distance(both, vertex) < 1e-7
    assert both[:, 0].max() > alone[:, 0].max() + 0.1    # and reaches towards the wall
    assert polygon_area(both) > 2.0 * polygon_area(alone)
    for vertex in both:                                  # every vertex is (nearly) in equilibrium
        inner = vertex + 1e-4 * (both.mean(axis=0) - vertex) / np.linalg.norm(both.mean(axis=0) - vertex)
        assert is_static_equilibrium([foot, palm], inner, MASS)


def test_non_coplanar_flat_feet_contain_hull():
    # Feet at different heights: the region contains the corners' hull (vertical forces).
    patches = [flat_foot(0.0, 0.12, z=0.0, mu=0.8), flat_foot(0.3, -0.1, z=0.2, mu=0.8)]
    polygon = static_equilibrium_polygon(patches, MASS)
    corners = np.vstack([p.corners[:, :2] for p in patches])
    hull = corners[ConvexHull(corners).vertices]
    for vertex in hull:
        assert polygon_distance(polygon, vertex) < 1e-6
    assert polygon_area(polygon) >= polygon_area(hull) - 1e-6


def test_clarabel_and_highs_agree():
    rng = np.random.default_rng(7)
    for _ in range(10):
        contacts = random_contacts(rng)
        patches = patches_of(contacts)
        a = static_equilibrium_polygon(patches, MASS, solver="clarabel")
        b = static_equilibrium_polygon(patches, MASS, solver="highs")
        assert (len(a) == 0) == (len(b) == 0)
        if len(a) >= 3:
            assert polygon_area(a) == pytest.approx(polygon_area(b), rel=1e-3, abs=1e-6)
            for v in a:
                assert polygon_distance(b, v) < 2e-4
            for v in b:
                assert polygon_distance(a, v) < 2e-4


def test_translation_and_mass_invariance():
    rng = np.random.default_rng(3)
    contacts = random_contacts(rng)
    while len(contacts) < 3:
        contacts = random_contacts(rng)
    offset = np.array([40.0, -25.0, 3.0])
    moved = [(p + offset, r, s, mu) for p, r, s, mu in contacts]
    a = static_equilibrium_polygon(patches_of(contacts), 1.0)
    b = static_equilibrium_polygon(patches_of(moved), 80.0)
    assert len(a) == len(b)
    if len(a) >= 3:
        assert polygon_area(a) == pytest.approx(polygon_area(b), rel=1e-4)
        for v in a:
            assert polygon_distance(b, v + offset[:2]) < 1e-6
    for _ in range(50):
        com = random_com(rng, contacts)
        assert is_static_equilibrium(patches_of(contacts), com, 1.0) == \
            is_static_equilibrium(patches_of(moved), com + offset[:2], 80.0)


def test_com_height_does_not_matter():
    rng = np.random.default_rng(5)
    for _ in range(20):
        contacts = random_contacts(rng)
        patches = patches_of(contacts)
        com = random_com(rng, contacts)
        expected = is_static_equilibrium(patches, com)
        for height in (-1.0, 0.9, 5.0):
            assert is_static_equilibrium(patches, np.append(com, height)) == expected


# ------------------------------------------------------------------ membership

def test_membership_agrees_with_polygon():
    rng = np.random.default_rng(11)
    margin = 2e-3
    checked = 0
    for _ in range(60):
        contacts = random_contacts(rng)
        patches = patches_of(contacts)
        polygon = static_equilibrium_polygon(patches, MASS)
        if len(polygon) < 3:
            continue
        assert is_convex_ccw(polygon, tolerance=-1e-12)
        centre = polygon.mean(axis=0)
        samples = [centre + rng.normal(0.0, 0.2, 2) for _ in range(20)] + list(polygon * 0.98 + centre * 0.02)
        for point in samples:
            distance = signed_distance(polygon, point)
            if distance > margin:
                assert not is_static_equilibrium(patches, point, MASS)
                checked += 1
            elif distance < -margin:
                assert is_static_equilibrium(patches, point, MASS)
                checked += 1
            assert (polygon_distance(polygon, point) == 0.0) == (distance <= 0.0)
    assert checked > 300


def test_agreement_with_independent_exact_lp():
    rng = np.random.default_rng(2024)
    disagreements = []
    feasible = 0
    n = 300
    for k in range(n):
        contacts = random_contacts(rng)
        patches = patches_of(contacts)
        com = random_com(rng, contacts)
        exact = exact_lp_feasible(contacts, com)
        feasible += exact
        if is_static_equilibrium(patches, com, MASS) != exact:
            disagreements.append((patches, com))
        if k % 3:
            continue                                     # polygons on a third of the stances (speed)
        polygon = static_equilibrium_polygon(patches, MASS, tolerance=1e-5)
        if (polygon_distance(polygon, com) == 0.0) != exact:
            # Only allowed within the polygon tolerance of its boundary.
            assert len(polygon) >= 3 and abs(signed_distance(polygon, com)) < 2e-5
    assert 0.2 * n < feasible < 0.8 * n                  # the sample is informative
    assert len(disagreements) == 0


def test_polygon_distance_matches_the_support_function():
    """clamber's one point-to-polygon distance against the dual formula max_d (d·p - h(d)), h the
    polygon's support function, over the edge normals and 20 000 other directions (exact to ~1e-9 m
    at these sizes); batched and single-point forms agree."""
    from clamber.model.geometry import distances_to_convex_polygon

    rng = np.random.default_rng(13)
    angles = np.linspace(0.0, 2.0 * math.pi, 20_000, endpoint=False)
    for _ in range(20):
        points = rng.normal(0.0, 0.3, (12, 2))
        polygon = points[ConvexHull(points).vertices]
        edges = np.roll(polygon, -1, axis=0) - polygon
        normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]
        directions = np.vstack([np.column_stack([np.cos(angles), np.sin(angles)]), normals])
        support = np.max(directions @ polygon.T, axis=1)
        queries = rng.normal(0.0, 0.5, (20, 2))
        reference = np.maximum(np.max(queries @ directions.T - support, axis=1), 0.0)
        batch = distances_to_convex_polygon(queries, polygon)
        np.testing.assert_allclose(batch, reference, atol=1e-6)
        assert [polygon_distance(polygon, q) for q in queries] == batch.tolist()
        assert polygon_distance(polygon, np.append(polygon.mean(axis=0), 7.0)) == 0.0
    assert polygon_distance(np.array([[1.0, 1.0]]), [4.0, 5.0]) == pytest.approx(5.0)
    assert polygon_distance(np.array([[0.0, 0.0], [2.0, 0.0]]), [1.0, -3.0]) == pytest.approx(3.0)
    assert polygon_distance(np.zeros((0, 2)), [1.0, 1.0]) == math.inf


def test_custom_pyramid_tangent():
    # A pyramid turned 45° on a slope along x holds only up to atan(μ/√2), like a turned foot.
    mu = 0.5
    normal = tilted_normal(math.radians(math.degrees(math.atan(mu / math.sqrt(2.0))) + 0.05), math.pi)
    rotation = frame_from_normal_and_heading(normal, 0.0)
    aligned = contact_patch([0.0, 0.0, 0.0], rotation, FOOT, mu)
    turned = ContactPatch(aligned.corners, aligned.normal, mu, rotation[:, 0] + rotation[:, 1])
    np.testing.assert_allclose(turned.tangent, (rotation[:, 0] + rotation[:, 1]) / math.sqrt(2.0), atol=1e-12)
    assert len(static_equilibrium_polygon([aligned])) == 4
    assert len(static_equilibrium_polygon([turned])) == 0
    assert is_static_equilibrium([aligned], [0.0, 0.0]) and not is_static_equilibrium([turned], [0.0, 0.0])


def test_clarabel_numerical_failure_falls_back_to_highs(monkeypatch):
    import clarabel

    import clamber.physics.statics as statics

    class Stalled:
        status = clarabel.SolverStatus.MaxIterations
        x = [0.0]

    foot = flat_foot(0.0, 0.0, mu=0.7)
    palm = contact_patch([0.5, 0.0, 1.2], frame_from_normal_up(np.array([-1.0, 0.0, 0.0])), PALM, 0.7)
    expected = static_equilibrium_polygon([foot, palm])
    original = statics._ClarabelSupport.__init__

    def stalled_init(self, generators, box):
        original(self, generators, box)
        self.solver = type("S", (), {"update": lambda *a, **k: None, "solve": lambda *a: Stalled()})()

    monkeypatch.setattr(statics._ClarabelSupport, "__init__", stalled_init)
    polygon = static_equilibrium_polygon([foot, palm])
    assert polygon_area(polygon) == pytest.approx(polygon_area(expected), rel=1e-4)
    with pytest.raises(ValueError):
        is_static_equilibrium([foot], [math.nan, 0.0])
