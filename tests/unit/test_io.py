"""Tests of clamber.formats.environment: SPEC §1 environment files, one test per rejection.

Every rejection must raise :class:`InputError` with a one-line message that
names the file, the field (or surface index) and the reason.

Vertex order: SPEC §1 says vertices are counter-clockwise seen from the contact
side and the normal follows the right-hand rule. A ground polygon listed
clockwise (seen from above) is therefore a valid polygon whose normal points
*down* — a ceiling. The loader accepts such a surface, but a start foot whose
sole (contact z axis, +Z for the identity quaternion) faces the other way is
rejected (``start.left_foot.quaternion: … off the normal of surfaces[0] …``),
and so is a goal that then has no upward-facing surface under it.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from clamber.errors import InputError
from clamber.formats.environment import environment_from_document, load_environment, read_document

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples" / "formats"

FLOOR = [[-1.0, -1.0, 0.0], [2.0, -1.0, 0.0], [2.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]
WALL = [[0.0, 0.6, 0.0], [2.0, 0.6, 0.0], [2.0, 0.6, 2.0], [0.0, 0.6, 2.0]]   # normal -y, faces the floor


def valid_document() -> dict:
    return {
        "format": "clamber.environment/1",
        "name": "unit",
        "friction": 0.5,
        "surfaces": [{"vertices": copy.deepcopy(FLOOR), "kind": "ground"},
                     {"vertices": copy.deepcopy(WALL), "kind": "wall", "friction": 0.8}],
        "start": {"left_foot": {"position": [0.0, 0.1, 0.0], "quaternion": [0, 0, 0, 1]},
                  "right_foot": {"position": [0.0, -0.1, 0.0], "quaternion": [0, 0, 0, 1]}},
        "goal": {"position": [1.5, 0.0, 0.0], "radius": 0.2},
    }


def write(tmp_path: Path, document: dict, name: str = "scene.yaml") -> Path:
    path = tmp_path / name
    text = json.dumps(document) if name.endswith(".json") else yaml.safe_dump(document)
    path.write_text(text)
    return path


def rejected(tmp_path: Path, document: dict, *expected: str, name: str = "scene.yaml") -> str:
    """Load ``document`` from a file; assert InputError whose one-line message holds the file and ``expected``."""
    path = write(tmp_path, document, name)
    with pytest.raises(InputError) as info:
        load_environment(path)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    for text in expected:
        assert text in message, f"{text!r} not in {message!r}"
    return message


def surface(document: dict, vertices: list) -> dict:
    document["surfaces"][0]["vertices"] = vertices
    return document


# --- valid files ------------------------------------------------------------------------------------------

def test_valid_document_loads(tmp_path):
    env = load_environment(write(tmp_path, valid_document()))
    assert env.name == "unit"
    assert len(env.surfaces) == 2
    np.testing.assert_allclose(env.surfaces[0].normal, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(env.surfaces[1].normal, [0, -1, 0], atol=1e-12)
    assert env.surfaces[0].friction == 0.5 and env.surfaces[1].friction == 0.8
    assert env.surfaces[1].kind == "wall"
    assert env.start["left_foot"].surface == 0
    assert env.goal.radius == 0.2


def test_sha256_is_hash_of_file_bytes(tmp_path):
    path = write(tmp_path, valid_document())
    path.write_text("# a comment changes the bytes, not the document\n" + path.read_text())
    env = load_environment(path)
    assert env.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    document, sha = read_document(path)
    assert sha == env.sha256 and document == env.document


def test_json_file_loads(tmp_path):
    path = write(tmp_path, valid_document(), "scene.json")
    env = load_environment(path)
    assert env.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


def test_shared_example_loads():
    path = EXAMPLES / "walk_flat_with_wall.yaml"
    env = load_environment(path)
    assert env.name == "walk_flat_with_wall"
    assert [s.kind for s in env.surfaces] == ["ground", "wall"]
    assert env.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert env.reached_goal(env.start) is False


def test_planarity_within_tolerance_is_accepted(tmp_path):
    # one corner lifted so that it lies 4 mm off the best-fit plane (tolerance 5 mm)
    corners = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    lift = 0.016   # a square with one corner raised by h deviates h/4 from its best-fit plane
    corners[2][2] = lift
    document = valid_document()
    document["surfaces"].append({"vertices": corners})
    env = environment_from_document(document, source="tilted.yaml")
    assert len(env.surfaces) == 3


# --- format and top level ---------------------------------------------------------------------------------

def test_missing_format(tmp_path):
    document = valid_document()
    del document["format"]
    rejected(tmp_path, document, "format", "missing")


def test_unknown_format(tmp_path):
    document = valid_document()
    document["format"] = "clamber.environment/2"
    rejected(tmp_path, document, "format", "clamber.environment/2", "unknown")


def test_unknown_top_level_field(tmp_path):
    document = valid_document()
    document["surfacez"] = []
    rejected(tmp_path, document, "surfacez", "unknown field")


def test_top_level_not_a_mapping(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(InputError, match="mapping") as info:
        load_environment(path)
    assert str(path) in str(info.value)


# --- polygons ---------------------------------------------------------------------------------------------

def test_non_planar_polygon(tmp_path):
    corners = copy.deepcopy(FLOOR)
    corners[2][2] = 0.1   # 25 mm off the best-fit plane
    message = rejected(tmp_path, surface(valid_document(), corners), "surfaces[0]", "non-planar")
    assert "mm" in message


def test_non_planar_just_above_tolerance(tmp_path):
    corners = [[0, 0, 0], [1, 0, 0], [1, 1, 0.024], [0, 1, 0]]   # 6 mm off
    document = valid_document()
    document["surfaces"].append({"vertices": corners})
    rejected(tmp_path, document, "surfaces[2]", "non-planar")


def test_non_convex_polygon(tmp_path):
    dart = [[-1, -1, 0], [2, -1, 0], [0.5, 0, 0], [2, 1, 0], [-1, 1, 0]]
    rejected(tmp_path, surface(valid_document(), dart), "surfaces[0]", "non-convex")


def test_self_intersecting_polygon(tmp_path):
    bowtie = [[-1, -1, 0], [2, 1, 0], [2, -1, 0], [-1, 1, 0]]
    rejected(tmp_path, surface(valid_document(), bowtie), "surfaces[0]")


def test_collinear_vertex_is_rejected(tmp_path):
    square = [[-1, -1, 0], [0.5, -1, 0], [2, -1, 0], [2, 1, 0], [-1, 1, 0]]
    rejected(tmp_path, surface(valid_document(), square), "surfaces[0]", "collinear")


def test_all_collinear_is_degenerate(tmp_path):
    rejected(tmp_path, surface(valid_document(), [[0, 0, 0], [1, 0, 0], [2, 0, 0]]), "surfaces[0]", "degenerate")


def test_too_few_vertices(tmp_path):
    rejected(tmp_path, surface(valid_document(), [[0, 0, 0], [1, 0, 0]]), "surfaces[0]", "degenerate", "3 distinct")


def test_no_vertices(tmp_path):
    rejected(tmp_path, surface(valid_document(), []), "surfaces[0]", "degenerate")


def test_repeated_vertex(tmp_path):
    corners = copy.deepcopy(FLOOR)
    corners.insert(2, list(corners[1]))
    rejected(tmp_path, surface(valid_document(), corners), "surfaces[0]", "degenerate", "repeated")


def test_zero_area(tmp_path):
    sliver = [[-1, -1, 0], [2, -1, 0], [2, -0.99999, 0]]
    rejected(tmp_path, surface(valid_document(), sliver), "surfaces[0]", "degenerate", "area")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_vertex(tmp_path, bad):
    corners = copy.deepcopy(FLOOR)
    corners[1][0] = bad
    # YAML writes .nan / .inf, which PyYAML reads back as floats
    rejected(tmp_path, surface(valid_document(), corners), "surfaces[0].vertices[1][0]", "not finite")


def test_non_finite_vertex_json(tmp_path):
    corners = copy.deepcopy(FLOOR)
    corners[3][1] = math.nan
    rejected(tmp_path, surface(valid_document(), corners), "surfaces[0].vertices[3][1]", "not finite",
             name="scene.json")


def test_vertex_not_a_point(tmp_path):
    corners = copy.deepcopy(FLOOR)
    corners[0] = [0, 0]
    rejected(tmp_path, surface(valid_document(), corners), "surfaces[0].vertices[0]", "3 numbers")


def test_huge_coordinate_is_rejected(tmp_path):
    corners = copy.deepcopy(FLOOR)
    corners[1][0] = 1e300
    rejected(tmp_path, surface(valid_document(), corners), "surfaces[0].vertices[1][0]", "out of range")


def test_unknown_surface_kind(tmp_path):
    document = valid_document()
    document["surfaces"][1]["kind"] = "ceiling"
    rejected(tmp_path, document, "surfaces[1].kind", "ceiling")


def test_unknown_surface_field(tmp_path):
    document = valid_document()
    document["surfaces"][1]["colour"] = "red"
    rejected(tmp_path, document, "surfaces[1]", "colour", "unknown")


def test_no_surfaces(tmp_path):
    document = valid_document()
    document["surfaces"] = []
    rejected(tmp_path, document, "surfaces", "non-empty")


# --- vertex order ---------------------------------------------------------------------------------------

def test_clockwise_wall_is_a_wall_facing_the_other_way(tmp_path):
    document = valid_document()
    document["surfaces"][1]["vertices"] = WALL[::-1]
    env = environment_from_document(document, source="cw_wall.yaml")
    np.testing.assert_allclose(env.surfaces[1].normal, [0, 1, 0], atol=1e-12)


def test_clockwise_ground_under_the_start_foot_is_rejected(tmp_path):
    # the same floor listed clockwise seen from above: its normal points down, so the feet
    # (z axis up) stand on its back; a second, correct floor holds the goal
    document = valid_document()
    document["surfaces"][0]["vertices"] = FLOOR[::-1]
    document["surfaces"].append({"vertices": [[1, -1, 0], [2, -1, 0], [2, 1, 0], [1, 1, 0]], "kind": "ground"})
    message = rejected(tmp_path, document, "start.left_foot.quaternion", "surfaces[0]", "normal")
    assert "180.0 deg" in message


def test_clockwise_ground_alone_leaves_the_goal_on_no_surface(tmp_path):
    document = valid_document()
    document["surfaces"][0]["vertices"] = FLOOR[::-1]
    document["start"]["left_foot"]["quaternion"] = [1, 0, 0, 0]    # feet upside down match the normal
    document["start"]["right_foot"]["quaternion"] = [1, 0, 0, 0]
    rejected(tmp_path, document, "goal.position", "no walking surface")


def test_start_foot_tilted_off_its_surface_normal(tmp_path):
    document = valid_document()
    half = math.radians(10.0) / 2
    document["start"]["right_foot"]["quaternion"] = [math.sin(half), 0, 0, math.cos(half)]
    rejected(tmp_path, document, "start.right_foot.quaternion", "10.0 deg", "surfaces[0]")


# --- friction, goal, quaternions, start ------------------------------------------------------------------

@pytest.mark.parametrize("value", [0, -0.3])
def test_non_positive_friction(tmp_path, value):
    document = valid_document()
    document["friction"] = value
    rejected(tmp_path, document, "friction", "positive")


@pytest.mark.parametrize("value", [0.0, -1])
def test_non_positive_surface_friction(tmp_path, value):
    document = valid_document()
    document["surfaces"][1]["friction"] = value
    rejected(tmp_path, document, "surfaces[1].friction", "positive")


def test_friction_not_a_number(tmp_path):
    document = valid_document()
    document["friction"] = "high"
    rejected(tmp_path, document, "friction", "number")


@pytest.mark.parametrize("value", [0, -0.2])
def test_non_positive_goal_radius(tmp_path, value):
    document = valid_document()
    document["goal"]["radius"] = value
    rejected(tmp_path, document, "goal.radius", "positive")


def test_missing_goal_radius(tmp_path):
    document = valid_document()
    del document["goal"]["radius"]
    rejected(tmp_path, document, "goal.radius")


def test_goal_on_no_surface(tmp_path):
    document = valid_document()
    document["goal"]["position"] = [5.0, 0.0, 0.0]
    rejected(tmp_path, document, "goal.position", "no walking surface")


def test_goal_far_above_the_surface(tmp_path):
    document = valid_document()
    document["goal"]["position"] = [1.5, 0.0, 1.0]
    rejected(tmp_path, document, "goal.position", "no walking surface")


@pytest.mark.parametrize("quaternion", [[0, 0, 0, 2], [0, 0, 0, 0], [0.1, 0, 0, 1]])
def test_non_unit_quaternion(tmp_path, quaternion):
    document = valid_document()
    document["start"]["left_foot"]["quaternion"] = quaternion
    rejected(tmp_path, document, "start.left_foot.quaternion", "unit length")


def test_quaternion_wrong_length(tmp_path):
    document = valid_document()
    document["start"]["left_foot"]["quaternion"] = [0, 0, 1]
    rejected(tmp_path, document, "start.left_foot.quaternion", "4 numbers")


def test_non_unit_obstacle_quaternion(tmp_path):
    document = valid_document()
    document["obstacles"] = [{"center": [1, 0, 1], "size": [0.1, 0.1, 0.1], "quaternion": [0, 0, 0.5, 0.5]}]
    rejected(tmp_path, document, "obstacles[0].quaternion", "unit length")


def test_start_foot_on_no_surface(tmp_path):
    document = valid_document()
    document["start"]["left_foot"]["position"] = [0.0, 0.1, 0.1]   # 10 cm above the floor
    rejected(tmp_path, document, "start.left_foot", "no surface")


def test_start_foot_outside_the_polygon(tmp_path):
    document = valid_document()
    document["start"]["right_foot"]["position"] = [-3.0, 0.0, 0.0]
    rejected(tmp_path, document, "start.right_foot", "no surface")


@pytest.mark.parametrize("foot", ["left_foot", "right_foot"])
def test_missing_start_foot(tmp_path, foot):
    document = valid_document()
    del document["start"][foot]
    rejected(tmp_path, document, f"start.{foot}", "missing")


def test_unknown_start_end_effector(tmp_path):
    document = valid_document()
    document["start"]["tail"] = {"position": [0, 0, 0], "quaternion": [0, 0, 0, 1]}
    rejected(tmp_path, document, "start", "tail")


def test_missing_start(tmp_path):
    document = valid_document()
    del document["start"]
    rejected(tmp_path, document, "start", "mapping")


def test_obstacles_not_a_list(tmp_path):
    document = valid_document()
    document["obstacles"] = 3
    rejected(tmp_path, document, "obstacles", "list")


def test_disturbance_probability_out_of_range(tmp_path):
    document = valid_document()
    document["disturbances"] = [{"region": {"center": [0, 0, 1], "size": [1, 1, 1]},
                                 "samples": [[0, 60, 0]], "probability": 1.5}]
    rejected(tmp_path, document, "disturbances[0].probability")


# --- files ------------------------------------------------------------------------------------------------

def test_yaml_syntax_error(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("format: clamber.environment/1\nsurfaces: [[0, 0, 0]\nstart: {\n")
    with pytest.raises(InputError) as info:
        load_environment(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "YAML" in message


def test_json_syntax_error(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"format": "clamber.environment/1", "surfaces": [,]}')
    with pytest.raises(InputError) as info:
        load_environment(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "JSON" in message


def test_not_utf8(tmp_path):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"\xff\xfe\x00format")
    with pytest.raises(InputError) as info:
        load_environment(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_missing_file(tmp_path):
    path = tmp_path / "absent.yaml"
    with pytest.raises(InputError) as info:
        load_environment(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "cannot read" in message


def test_directory_is_unreadable(tmp_path):
    with pytest.raises(InputError) as info:
        load_environment(tmp_path)
    assert str(tmp_path) in str(info.value) and "cannot read" in str(info.value)


def test_message_is_one_line_even_for_multiline_values(tmp_path):
    document = valid_document()
    document["format"] = "line one\nline two"
    message = rejected(tmp_path, document, "format")
    assert "\n" not in message


def test_deeply_nested_json(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(InputError) as info:
        load_environment(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_unknown_nested_fields(tmp_path):
    document = valid_document()
    document["goal"]["tolerance"] = 0.1
    rejected(tmp_path, document, "goal", "tolerance", "unknown")
    document = valid_document()
    document["start"]["left_foot"]["surface"] = 0
    rejected(tmp_path, document, "start.left_foot", "surface", "unknown")
    document = valid_document()
    document["obstacles"] = [{"center": [1, 0, 1], "size": [0.1, 0.1, 0.1], "color": "red"}]
    rejected(tmp_path, document, "obstacles[0]", "color", "unknown")


def test_huge_integer(tmp_path):
    document = valid_document()
    document["friction"] = 10 ** 400
    rejected(tmp_path, document, "friction", "out of range")
