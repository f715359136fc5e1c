"""The §5.11 scene families against the text's and the released code's parameters (clamber.scenes.corridors)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.scenes import load_scene, scene_document

SEEDS = range(6)


def _surfaces(name: str, seed: int, kind: str) -> list[np.ndarray]:
    return [np.array(s["vertices"]) for s in scene_document(name, seed)["surfaces"] if s["kind"] == kind]


def _is_flat_patch(v: np.ndarray) -> bool:
    return len(v) == 4 and np.ptp(v[:, 2]) == 0.0 and np.ptp(v[:, 0]) in (0.5, 1.5)


@pytest.mark.parametrize("name", ["two_corridor", "two_staircase"])
def test_floor_is_rooms_of_4_5_by_6_m_and_4_5_m_corridors_of_1_5_m_patches(name):
    flat_cells, rubble_quads = set(), 0
    for seed in SEEDS:
        for v in _surfaces(name, seed, "ground"):
            if _is_flat_patch(v):
                lo = v[:, :2].min(axis=0)
                flat_cells.add((round(float(lo[0]), 6), round(float(lo[1]), 6)))
            else:
                rubble_quads += 1
                assert len(v) == 4 and np.ptp(v[:, :2], axis=0).max() <= 0.9 + 1e-9  # corners ≤ 0.45 m out
    xs = sorted({x for x, _ in flat_cells})
    ys = sorted({y for _, y in flat_cells})
    assert ys == [-3.0, -1.5, 0.0, 1.5], "rooms 6 m wide in 1.5 m rows"
    room_x = [-1.5, 0.0, 1.5, 7.5, 9.0, 10.5]
    assert set(room_x) <= set(xs) and min(xs) == -1.5 and max(xs) == 10.5
    corridor = {(x, y) for x, y in flat_cells if 3.0 <= x < 7.5}
    assert {y for _, y in corridor} == {-3.0, 1.5}, "corridors only along the first and last rows"
    assert rubble_quads > 0


def test_rubble_quads_are_the_released_codes():
    tilts, heights, turns = [], [], []
    for seed in SEEDS:
        env = load_scene("two_corridor", seed)
        for s in env.surfaces:
            if s.kind == "ground" and s.tilt > 0.0:
                tilts.append(math.degrees(s.tilt))
                heights.append(float(s.vertices[:, 2].mean()))
                edge = s.vertices[1, :2] - s.vertices[0, :2]
                turns.append(math.degrees(math.atan2(edge[1], edge[0])))
    # roll, pitch U[-20°, 20°]: the normal tilts at most acos(cos²20°) ≈ 27.9°
    assert max(tilts) <= 27.95 and max(tilts) > 20.0 and np.median(tilts) > 5.0
    assert max(np.abs(heights)) < 0.05 + 0.45 * math.sin(math.radians(28.0))
    assert np.ptp(turns) > 300.0, "yaw uniform over the full circle"


def test_half_the_patches_are_rubble():
    flat = rubble = 0
    for seed in range(10):
        vs = _surfaces("two_corridor", seed, "ground")
        n_flat = sum(1 for v in vs if _is_flat_patch(v))
        assert (len(vs) - n_flat) % 9 == 0, "3 x 3 quads per rubble patch"
        flat += n_flat
        rubble += (len(vs) - n_flat) // 9
    assert flat + rubble == 10 * 30
    assert 0.4 < rubble / (flat + rubble) < 0.6


@pytest.mark.parametrize("seed", SEEDS)
def test_staircase_rises_1_to_1_5_m_over_9_stairs_half_a_metre_deep(seed):
    env = load_scene("two_staircase", seed)
    rise = float(env.goal.position[2])
    assert 1.0 <= rise <= 1.5
    for y_lo in (-3.0, 1.5):
        stairs = set()
        for s in env.surfaces:
            centre = s.vertices.mean(axis=0)
            if s.kind != "ground" or not (3.0 < centre[0] < 7.5 and y_lo < centre[1] < y_lo + 1.5):
                continue
            k = math.floor((centre[0] - 3.0) / 0.5)
            stairs.add(k)
            if s.tilt == 0.0:   # a flat stair: 0.5 m deep, 1.5 m wide, exactly k rises up
                assert np.ptp(s.vertices[:, 0]) == pytest.approx(0.5) and np.ptp(s.vertices[:, 1]) == 1.5
                assert centre[2] == pytest.approx(k * rise / 9, abs=1e-6)
            else:
                assert abs(centre[2] - k * rise / 9) < 0.05 + 0.45 * math.sin(math.radians(28.0))
        assert stairs == set(range(9))


def test_staircase_rise_is_uniform_over_seeds():
    rises = [scene_document("two_staircase", seed)["goal"]["position"][2] for seed in range(40)]
    assert min(rises) >= 1.0 and max(rises) <= 1.5
    assert min(rises) < 1.1 and max(rises) > 1.4


def test_walls_surround_the_rooms_and_line_the_corridors_with_doors():
    for seed in SEEDS:
        env = load_scene("two_corridor", seed)
        walls = [s for s in env.surfaces if s.kind == "wall"]
        flat = [s for s in walls if abs(s.normal[2]) < 1e-9]
        for s in flat:   # flat wall patch: 1.5 m long, 0.95–1.95 m above the floor
            assert s.vertices[:, 2].min() == pytest.approx(0.95) and s.vertices[:, 2].max() == pytest.approx(1.95)
            assert max(np.ptp(s.vertices[:, 0]), np.ptp(s.vertices[:, 1])) == pytest.approx(1.5)
        for s in walls:
            assert 0.95 < s.vertices[:, 2].mean() < 1.95
        # the doors: nothing at the lower room's +X side (x = 3) or the upper room's −X side (x = 7.5)
        # in the corridor rows; room end walls everywhere else
        end_walls = [s for s in walls if abs(s.normal[0]) > abs(s.normal[1])]
        for s in end_walls:
            y = s.vertices[:, 1].mean()
            x = s.vertices[:, 0].mean()
            if abs(x - 3.0) < 0.5 or abs(x - 7.5) < 0.5:
                assert -1.5 < y < 1.5, f"seed {seed}: an end wall in a door at ({x:.2f}, {y:.2f})"
        sides = {round(float(np.sign(s.vertices[:, 1].mean()) * 1.5), 1) for s in walls
                 if 3.5 < s.vertices[:, 0].mean() < 7.0}
        assert sides == {-1.5, 1.5}, "walls line both corridors"


def test_staircase_walls_follow_the_stairs():
    env = load_scene("two_staircase", 2)
    rise = float(env.goal.position[2])
    for s in env.surfaces:
        centre = s.vertices.mean(axis=0)
        if s.kind == "wall" and 3.0 < centre[0] < 7.5:
            floor = rise * (centre[0] - 3.0) / 4.5
            assert 0.95 < centre[2] - floor < 1.95
