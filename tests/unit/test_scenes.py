"""Built-in scenes (clamber.scenes): validity, determinism, and the dissertation's numbers."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from clamber.errors import InputError
from clamber.formats.environment import environment_from_document
from clamber.scenes import SCENES, SceneInfo, list_scenes, load_scene, scene_document

NAMES = [
    "flat", "stairs", "walk_flat_with_wall", "random_surfaces", "two_corridor", "two_staircase",
    "wide_gap", "steep_slope", "slope_25", "rubble_field", "rubble_corridor", "narrow_flat", "rubble_with_wall",
    "oil_platform", "oil_platform_y_wind",
]
SEEDED = [info.name for info in list_scenes() if info.seeded]
MASS = 93.0
FOOT = np.array([[-0.11, -0.065], [0.11, -0.065], [0.11, 0.065], [-0.11, 0.065], [0.0, 0.0]])


def roll_pitch(normal: np.ndarray) -> tuple[float, float]:
    """(roll, pitch) in degrees of a tile ``Ry(pitch) Rx(roll)`` from its normal."""
    return math.degrees(math.asin(-normal[1])), math.degrees(math.atan2(normal[0], normal[2]))


def plain_json(value) -> bool:
    if isinstance(value, dict):
        return all(isinstance(k, str) and plain_json(v) for k, v in value.items())
    if isinstance(value, list):
        return all(plain_json(v) for v in value)
    return type(value) in (str, int, float, bool) or value is None


# --- registry -------------------------------------------------------------------------------------

def test_registry_names_and_infos():
    assert sorted(SCENES) == sorted(NAMES)
    infos = list_scenes()
    assert [i.name for i in infos] == list(SCENES)
    for info in infos:
        assert isinstance(info, SceneInfo)
        assert info.description and info.chapter
        assert SCENES[info.name][0] is info
    chapters = {i.name: i.chapter for i in infos}
    assert chapters["random_surfaces"] == "Ch. IV §4.6.1"
    assert chapters["two_corridor"] == "Ch. V §5.11.1" and chapters["two_staircase"] == "Ch. V §5.11.2"
    assert chapters["wide_gap"] == "Ch. VI §6.7.1" and chapters["rubble_corridor"] == "Ch. VI §6.7.4"
    assert chapters["oil_platform"] == "Ch. VII §7.8.4"


def test_unknown_name_lists_the_available_ones():
    with pytest.raises(InputError) as excinfo:
        scene_document("nowhere")
    message = str(excinfo.value)
    assert "unknown environment 'nowhere'" in message
    for name in NAMES:
        assert name in message
    with pytest.raises(InputError):
        load_scene("nowhere", seed=1)


# --- every scene ------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
def test_loads_for_seeds_0_to_4(name):
    for seed in range(5):
        doc = scene_document(name, seed)
        assert doc["format"] == "clamber.environment/1"
        assert plain_json(doc), "documents hold only plain JSON data"
        assert json.loads(json.dumps(doc)) == doc
        env = load_scene(name, seed)
        assert env.name == name
        assert env.source == f"builtin:{name}?seed={seed}"
        assert env.document == doc
        # the same document through the public validator directly
        environment_from_document(json.loads(json.dumps(doc)))


@pytest.mark.parametrize("name", NAMES)
def test_deterministic(name):
    first = json.dumps(scene_document(name, 3), sort_keys=True)
    assert json.dumps(scene_document(name, 3), sort_keys=True) == first
    other = json.dumps(scene_document(name, 4), sort_keys=True)
    if name in SEEDED:
        assert other != first
    else:
        assert other == first


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_surface_orientation_start_and_goal(name, seed):
    env = load_scene(name, seed)
    for s in env.surfaces:
        if s.kind == "ground":
            assert s.normal[2] > 0.5, f"ground surface {s.index} faces up"
        else:
            assert s.kind == "wall"
            assert abs(s.normal[2]) < 0.5, f"wall {s.index} is roughly vertical"
    # feet side by side, flat, on a flat surface that nothing covers
    left, right = env.start["left_foot"], env.start["right_foot"]
    np.testing.assert_allclose(left.position - right.position, [0.0, 0.2, 0.0], atol=1e-9)
    np.testing.assert_allclose(left.rotation, np.eye(3), atol=1e-12)
    for foot in (left, right):
        support = env.surfaces[foot.surface]
        assert support.kind == "ground" and support.tilt < 1e-9
        for dx, dy in FOOT:
            hits = env.index.project_down(foot.position[0] + dx, foot.position[1] + dy)
            assert hits and hits[0].surface is support, "the foot is on the top surface"
    if name not in ("two_corridor", "two_staircase"):
        np.testing.assert_allclose(env.start.feet_midpoint, [0.0, 0.0, 0.0], atol=1e-12)
    # the goal lies on a flat walking surface, the top one there
    g = env.goal.position
    hits = env.index.project_down(g[0], g[1])
    assert env.goal.radius == pytest.approx(0.2)
    assert hits and hits[0].surface.tilt < 1e-9 and hits[0].distance == pytest.approx(g[2])


@pytest.mark.parametrize("name", ["rubble_corridor", "two_corridor", "two_staircase", "random_surfaces"])
def test_walls_face_the_path(name):
    env = load_scene(name, 1)
    walls = [s for s in env.surfaces if s.kind == "wall"]
    assert walls
    for s in walls:
        if name in ("two_corridor", "two_staircase"):  # rooms x ∈ [-1.5, 3] and [7.5, 12], corridors y = ±2.25
            if abs(s.normal[0]) > abs(s.normal[1]):  # a room's end wall faces its room
                centre_x = 0.75 if s.origin[0] < 5.25 else 9.75
                assert s.normal[0] * (centre_x - s.origin[0]) > 0
            else:
                in_corridor = 3.0 < s.origin[0] < 7.5
                centre = 2.25 * np.sign(s.origin[1]) if in_corridor else 0.0
                assert s.normal[1] * (centre - s.origin[1]) > 0
        else:
            assert s.normal[1] * s.origin[1] < 0


# --- scene-specific numbers ---------------------------------------------------------------------------

def test_flat_goal_3m_ahead():
    env = load_scene("flat")
    assert len(env.surfaces) == 1
    np.testing.assert_allclose(env.goal.position, [3.0, 0.0, 0.0])


def test_stairs_go_up_to_the_goal():
    env = load_scene("stairs")
    heights = [s.origin[2] for s in env.surfaces]
    assert heights == sorted(heights) and len(set(np.round(heights, 6))) == len(heights)
    rises = np.diff(heights)
    assert np.all((rises >= 0.1) & (rises <= 0.15))
    assert env.goal.position[2] == pytest.approx(heights[-1])


def test_walk_flat_with_wall_matches_spec_example():
    doc = scene_document("walk_flat_with_wall")
    assert [s["kind"] for s in doc["surfaces"]] == ["ground", "wall"]
    assert doc["goal"] == {"position": [1.2, 0.0, 0.0], "radius": 0.2}
    import yaml

    example = Path(__file__).resolve().parents[2] / "docs" / "examples" / "formats" / "walk_flat_with_wall.yaml"
    assert json.loads(json.dumps(yaml.safe_load(example.read_text()))) == doc  # 0 == 0.0 in Python


def test_wide_gap_is_half_a_metre():
    env = load_scene("wide_gap")
    a, b = sorted(env.surfaces, key=lambda s: s.origin[0])
    assert b.vertices[:, 0].min() - a.vertices[:, 0].max() == pytest.approx(0.5)
    assert a.vertices[:, 0].max() < env.goal.position[0] - env.goal.radius
    assert env.goal.position[0] > b.vertices[:, 0].min()


@pytest.mark.parametrize("name, degrees", [("steep_slope", 30.0), ("slope_25", 25.0)])
def test_slopes_3m_down(name, degrees):
    env = load_scene(name)
    slopes = [s for s in env.surfaces if s.tilt > 1e-6]
    assert len(slopes) == 1
    slope = slopes[0]
    assert math.degrees(slope.tilt) == pytest.approx(degrees)
    assert slope.normal[0] > 0, "descends towards +X, the goal"
    edge = slope.vertices[1] - slope.vertices[0]
    assert np.linalg.norm(edge) == pytest.approx(3.0)
    assert env.goal.position[2] == pytest.approx(-3.0 * math.sin(math.radians(degrees)))
    assert env.friction == pytest.approx(0.5)


@pytest.mark.parametrize("seed", range(5))
def test_rubble_field_14_tiles_within_20_degrees(seed):
    env = load_scene("rubble_field", seed)
    assert len(env.surfaces) == 16
    start, tiles, goal_patch = env.surfaces[0], env.surfaces[1:15], env.surfaces[15]
    assert start.tilt < 1e-9 and goal_patch.tilt < 1e-9
    assert len(tiles) == 14
    for tile in tiles:
        roll, pitch = roll_pitch(tile.normal)
        assert abs(roll) <= 20.0 + 1e-6 and abs(pitch) <= 20.0 + 1e-6
    assert any(t.tilt > math.radians(5) for t in tiles)
    assert np.linalg.norm(env.goal.position - env.start.feet_midpoint) == pytest.approx(3.4)


@pytest.mark.parametrize("seed", range(5))
def test_random_surfaces_2_to_4m_tilted(seed):
    env = load_scene("random_surfaces", seed)
    assert 2.0 <= env.goal.position[0] <= 4.0
    ground = [s for s in env.surfaces if s.kind == "ground"]
    assert len(ground) >= 15
    limit = math.degrees(math.acos(math.cos(math.radians(20)) ** 2))  # roll and pitch both at 20°
    assert all(math.degrees(s.tilt) <= limit + 1e-6 for s in ground)
    assert sum(s.tilt > math.radians(5) for s in ground) >= len(ground) // 2
    assert all(len(s.vertices) == 4 for s in env.surfaces)


def test_random_surfaces_lengths_vary():
    lengths = {round(scene_document("random_surfaces", s)["goal"]["position"][0], 3) for s in range(10)}
    assert len(lengths) == 10 and min(lengths) >= 2.0 and max(lengths) <= 4.0


@pytest.mark.parametrize("name", ["two_corridor", "two_staircase"])
@pytest.mark.parametrize("seed", range(3))
def test_two_rooms(name, seed):
    env = load_scene(name, seed)
    assert -1.5 < env.start.feet_midpoint[0] < 3.0, "start in the lower room"
    assert 7.5 < env.goal.position[0] < 12.0, "goal in the upper room"
    rise = env.goal.position[2]
    if name == "two_corridor":
        assert rise == 0.0
    else:
        assert 1.0 <= rise <= 1.5
        # 9 stairs per corridor, 0.5 m deep, the rise split equally
        for row in (-2.25, 2.25):
            levels = set()
            for s in env.surfaces:
                if s.kind == "ground" and 3.0 < s.origin[0] < 7.5 and abs(s.origin[1] - row) < 0.75:
                    step = math.floor((s.origin[0] - 3.0) / 0.5)
                    levels.add(step)
                    assert step * rise / 9 - 0.2 < s.origin[2] < step * rise / 9 + 0.2
            assert levels == set(range(9))


def test_two_corridor_patches_are_half_rubble():
    tiled = 0
    total = 0
    for seed in range(5):
        doc = scene_document("two_corridor", seed)
        ground = [np.array(s["vertices"]) for s in doc["surfaces"] if s["kind"] == "ground"]
        big = sum(1 for v in ground if np.ptp(v[:, 0]) > 1.4)
        small = len(ground) - big
        tiled += small // 9
        total += big + small // 9
    assert total == 5 * 30  # two rooms of 3 x 4 patches, two corridors of 3
    assert 0.3 < tiled / total < 0.7


def test_rubble_corridor_walls_at_palm_distance():
    env = load_scene("rubble_corridor", 2)
    walls = [s for s in env.surfaces if s.kind == "wall"]
    assert {np.sign(s.origin[1]) for s in walls} == {-1.0, 1.0}
    for s in walls:
        assert 0.55 <= abs(s.origin[1]) <= 0.75
        assert s.origin[2] - 0.5 < 1.45 < s.origin[2] + 0.75  # spans the shoulder height
    assert 3.0 <= env.goal.position[0] <= 4.0


def test_narrow_flat_lateral_pushes():
    env = load_scene("narrow_flat")
    (strip,) = env.surfaces
    width = np.ptp(strip.vertices[:, 1])   # issue 13 item 7: 2.2 x 0.7 m (was 4 x 0.6 m)
    assert width == pytest.approx(0.7) and np.ptp(strip.vertices[:, 0]) == pytest.approx(2.2)
    (d,) = env.disturbances
    np.testing.assert_allclose(sorted(d.samples.tolist()), [[0, -0.6 * MASS, 0], [0, 0.6 * MASS, 0]])
    assert d.probability == pytest.approx(0.01)
    lo, hi = d.center - d.size / 2, d.center + d.size / 2
    assert np.all(lo[:2] <= strip.vertices[:, :2].min(axis=0))
    assert np.all(hi[:2] >= strip.vertices[:, :2].max(axis=0))
    assert lo[2] <= 0.87 <= hi[2]


def test_rubble_with_wall_pushes_and_one_wall():
    env = load_scene("rubble_with_wall", 0)
    walls = [s for s in env.surfaces if s.kind == "wall"]
    assert len(walls) == 1
    (d,) = env.disturbances
    np.testing.assert_allclose(d.samples, [[0, v * MASS, 0] for v in (0.5, 0.6, 0.7, 0.8)])
    # out of palm reach (0.65 m from a shoulder at y = 0.2) from the straight line y = 0
    assert walls[0].origin[1] - 0.2 > 0.65
    # issue 13 item 7: the wall plane y = 1.1 m, 4 x 4 stones 0.35 x 0.3 m (z ±0.05, roll/pitch ±20°)
    # between a start pad and a landing over a 2.0 x 1.8 m corridor, goal (1.8, 0)
    assert np.allclose(walls[0].vertices[:, 1], 1.1)
    grounds = [s for s in env.surfaces if s.kind == "ground"]
    stones = grounds[1:-1]
    assert len(stones) == 16
    for stone in stones:
        edges = np.linalg.norm(np.diff(np.vstack([stone.vertices, stone.vertices[:1]]), axis=0), axis=1)
        assert sorted(edges.tolist()) == pytest.approx([0.3, 0.3, 0.35, 0.35], abs=1e-5)
        assert abs(stone.origin[2]) <= 0.05 + 1e-9
        assert np.degrees(np.arccos(stone.normal[2])) <= 20.0 * np.sqrt(2) + 1e-6
    xy = np.vstack([s.vertices[:, :2] for s in grounds])
    assert np.ptp(xy[:, 1]) == pytest.approx(1.8, abs=0.05)
    assert 0.0 >= xy[:, 0].min() and xy[:, 0].max() == pytest.approx(2.0)
    np.testing.assert_allclose(env.goal.position[:2], [1.8, 0.0])


def test_oil_platform_shelter_and_obstacles():
    env = load_scene("oil_platform")
    assert len(env.obstacles) >= 3
    assert any(s.kind == "wall" for s in env.surfaces)

    def pushed(point):
        return sum(bool(np.all(np.abs(point - d.center) <= d.size / 2 - 1e-9)) for d in env.disturbances)

    for d in env.disturbances:
        np.testing.assert_allclose(d.samples, [[-v * MASS, 0, 0] for v in (0.6, 0.7, 0.8)])
    assert pushed(np.array([1.7, 0.0, 0.9])) == 0, "sheltered behind the central cabinet"
    for point in ([0.0, 0.0, 0.9], [1.7, 1.5, 0.9], [1.7, -1.5, 0.9], [5.0, 0.0, 0.9], [6.0, 0.0, 0.9]):
        assert pushed(np.array(point)) == 1, point  # exactly one region: they do not overlap
    # neither the start nor the goal is inside an obstacle
    for point in (env.start.feet_midpoint, env.goal.position):
        for b in env.obstacles:
            local = b.rotation.T @ (point - b.center)
            assert np.any(np.abs(local) > b.size / 2)


def test_oil_platform_y_wind_shelter():
    env = load_scene("oil_platform_y_wind")

    def pushed(point):
        return sum(bool(np.all(np.abs(point - d.center) <= d.size / 2 - 1e-9)) for d in env.disturbances)

    for d in env.disturbances:
        np.testing.assert_allclose(d.samples, [[0, v * MASS, 0] for v in (0.6, 0.7, 0.8)])
    assert pushed(np.array([3.0, 1.2, 0.9])) == 0, "sheltered on the cabinet's +Y side"
    for point in ([0.0, 0.0, 0.9], [3.0, -1.5, 0.9], [5.0, 1.2, 0.9], [6.0, 0.0, 0.9]):
        assert pushed(np.array(point)) == 1, point
