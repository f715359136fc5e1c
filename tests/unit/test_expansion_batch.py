"""The batched pieces of an expansion (issue 10) against their one-at-a-time definitions.

Contact frames, footprint snapping, palm ray casts, vertical projections with a
height per point, and contact identities are computed for a whole expansion
at once; each must give what the scalar definition gives, row by row.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.builtin.transition import frames_from_normals_and_headings, snap_inside
from clamber.model.geometry import frame_from_normal_and_heading, rectangle_corners
from clamber.model.spatial import SurfaceIndex
from clamber.model.types import Contact, Stance, State, Surface, contact_keys


def polygon(index: int, center, radius: float, sides: int, tilt: float, yaw: float, kind: str = "ground") -> Surface:
    """A regular polygon around ``center``, tilted by ``tilt`` about the axis at ``yaw``, CCW seen from its normal."""
    angles = 2.0 * math.pi * np.arange(sides) / sides
    flat = np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(sides)])
    c, s = math.cos(yaw), math.sin(yaw)
    axis = np.array([c, s, 0.0])
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    tilt_rotation = np.eye(3) + math.sin(tilt) * k + (1 - math.cos(tilt)) * k @ k   # Rodrigues
    return Surface.from_vertices(index, np.asarray(center) + flat @ tilt_rotation.T, 0.6, kind)


def snap_one(surface: Surface, position, rotation, corners, snap_max: float, iterations: int = 8):
    """Footprint snapping of one contact, as Ch. III's transition model defines it (the scalar reference)."""
    a, b = surface.halfplanes
    local = surface.to_local(position + corners @ rotation.T)[:, :2]
    shift = np.zeros(2)
    for _ in range(iterations):
        slack = (local + shift) @ a.T - b
        worst = np.unravel_index(int(np.argmax(slack)), slack.shape)
        violation = float(slack[worst])
        if violation <= 0.0:
            break
        shift -= a[worst[1]] * (violation + 1e-4)
        if float(np.linalg.norm(shift)) > snap_max:
            return position
    else:
        if float(np.max((local + shift) @ a.T - b)) > 0.0:
            return position
    return position + surface.rotation[:, :2] @ shift


@pytest.fixture(scope="module")
def rubble() -> list[Surface]:
    rng = np.random.default_rng(7)
    return [polygon(i, [rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(0, 0.3)], rng.uniform(0.12, 0.3),
                    int(rng.integers(3, 8)), rng.uniform(0, 0.4), rng.uniform(-math.pi, math.pi))
            for i in range(12)]


def test_frames_match_the_scalar_frame_row_by_row():
    rng = np.random.default_rng(3)
    normals = rng.normal(size=(40, 3))
    normals[:, 2] = np.abs(normals[:, 2]) + 0.2
    headings = rng.uniform(-math.pi, math.pi, 40)
    normals[0], headings[0] = [1.0, 0.0, 0.0], 0.0   # the heading along a vertical normal: the +Z fallback
    cosines = np.array([math.cos(h) for h in headings])
    sines = np.array([math.sin(h) for h in headings])
    frames = frames_from_normals_and_headings(normals, cosines, sines)
    for frame, normal, heading in zip(frames, normals, headings):   # the same arithmetic: the same bits
        np.testing.assert_array_equal(frame, frame_from_normal_and_heading(normal, float(heading)))
    np.testing.assert_allclose(frames[0][:, 0], [0.0, 0.0, 1.0], atol=1e-12)


def test_snap_inside_matches_the_scalar_reference(rubble):
    index = SurfaceIndex(rubble)
    rng = np.random.default_rng(11)
    corners = rectangle_corners((0.2, 0.12))
    surfaces = rng.integers(0, len(rubble), 300)
    positions, rotations = [], []
    for s in surfaces:
        surface = rubble[s]
        offset = rng.uniform(-0.25, 0.25, 2)   # many footprints overhang an edge, some far off
        positions.append(surface.origin + surface.rotation[:, :2] @ offset)
        rotations.append(frame_from_normal_and_heading(surface.normal, float(rng.uniform(-math.pi, math.pi))))
    positions, rotations = np.array(positions), np.array(rotations)
    footprints = np.stack([corners, rectangle_corners((0.26, 0.1))])
    which = rng.integers(0, 2, 300)
    snapped = snap_inside(index, surfaces, positions, rotations, footprints, which, 0.06)
    expected = np.array([snap_one(rubble[s], p, r, footprints[w], 0.06)
                         for s, p, r, w in zip(surfaces, positions, rotations, which)])
    np.testing.assert_allclose(snapped, expected, atol=1e-12)
    moved = np.any(np.abs(expected - positions) > 0.0, axis=1)
    assert 20 < moved.sum() < 280   # the scenes exercise both outcomes
    one = snap_inside(index, surfaces, positions, rotations, corners[None], np.zeros(300, dtype=int), 0.06)
    np.testing.assert_allclose(one, [snap_one(rubble[s], p, r, corners, 0.06)
                                     for s, p, r in zip(surfaces, positions, rotations)], atol=1e-12)
    assert snap_inside(index, surfaces[:0], positions[:0], rotations[:0], corners[None], which[:0], 0.06).shape == (0, 3)


def brute_force_ray(surfaces: list[Surface], origin, direction, max_distance: float):
    """First surface hit from its free side: every surface, one by one (the definition)."""
    direction = direction / np.linalg.norm(direction)
    best = None
    for s in surfaces:
        facing = float(direction @ s.normal)
        if facing >= -1e-9:
            continue
        t = float((s.origin - origin) @ s.normal) / facing
        if 0.0 <= t <= max_distance and (best is None or t < best[1]):
            if s.inside_margin(origin + t * direction) >= 0.0:
                best = (s.index, t)
    return best


def test_raycast_batch_matches_each_ray_cast_alone():
    rng = np.random.default_rng(5)
    walls = [polygon(i, [rng.uniform(0.3, 1.2), rng.uniform(-0.8, 0.8), rng.uniform(0.8, 1.5)], rng.uniform(0.3, 0.6),
                     int(rng.integers(3, 7)), math.pi / 2 + rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5), "wall")
             for i in range(16)]
    index = SurfaceIndex(walls)
    origins = np.column_stack([np.zeros(200), rng.uniform(-0.5, 0.5, 200), rng.uniform(0.9, 1.4, 200)])
    directions = np.column_stack([np.ones(200), rng.uniform(-1, 1, 200), rng.uniform(-0.6, 0.6, 200)]) * 2.0
    found, points, distances = index.raycast_batch(origins, directions, 1.5)
    hits = 0
    for i in range(200):
        expected = brute_force_ray(walls, origins[i], directions[i], 1.5)
        if expected is None:
            assert found[i] == -1 and math.isinf(distances[i]) and np.isnan(points[i]).all()
            continue
        hits += 1
        assert found[i] == expected[0]
        assert distances[i] == pytest.approx(expected[1], abs=1e-12)
        np.testing.assert_allclose(points[i], origins[i] + expected[1] * directions[i] / np.linalg.norm(directions[i]),
                                   atol=1e-12)
        single = index.raycast(origins[i], directions[i], 1.5)
        assert single is not None and single.surface.index == expected[0]
    assert 20 < hits < 200


def test_project_down_batch_takes_a_reference_height_per_point(rubble):
    index = SurfaceIndex(rubble)
    rng = np.random.default_rng(2)
    xy = np.array([rubble[i].origin[:2] for i in rng.integers(0, len(rubble), 150)]) + rng.uniform(-0.3, 0.3, (150, 2))
    reference = rng.uniform(-0.1, 0.4, 150)
    found, heights = index.project_down_batch(xy, reference, 0.15)
    for i in range(150):
        one, z = index.project_down_batch(xy[i:i + 1], float(reference[i]), 0.15)
        assert found[i] == one[0]
        if one[0] >= 0:
            assert heights[i] == z[0]
    assert 20 < (found >= 0).sum() < 150


def test_contact_keys_batch_equals_each_contact_key():
    rng = np.random.default_rng(1)
    positions = rng.normal(size=(30, 3))
    rotations = np.array([frame_from_normal_and_heading(n, h) for n, h in
                          zip(rng.normal(size=(30, 3)) + [0, 0, 3], rng.uniform(-3, 3, 30))])
    surfaces = rng.integers(0, 9, 30)
    for resolution in (1e-3, 1e-2):
        batch = contact_keys(surfaces, positions, rotations, resolution)
        for key, s, p, r in zip(batch, surfaces, positions, rotations):
            assert key == Contact("left_foot", p, r, int(s)).key(resolution)
    given = Contact("left_foot", positions[0], rotations[0], int(surfaces[0]), identity=batch[0])
    assert given.identity is batch[0]


def test_stance_and_state_keys_are_computed_once():
    rotation = np.eye(3)
    stance = Stance({"right_foot": Contact("right_foot", np.array([0.0, -0.1, 0.0]), rotation, 0),
                     "left_foot": Contact("left_foot", np.array([0.0, 0.1, 0.0]), rotation, 0)})
    assert stance.end_effectors == ("left_foot", "right_foot")
    state = State(stance, "left_foot")
    assert state.key() is state.key()
    assert state.key() == (stance.key(), "left_foot")
    moved = stance.replace(Contact("left_foot", np.array([0.3, 0.1, 0.0]), rotation, 0))
    assert moved.key() != stance.key() and moved.end_effectors == stance.end_effectors
    assert stance.feet_midpoint.tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError):
        stance.feet_midpoint[0] = 1.0   # shared, cached: read-only
