"""The Talos robot description (conf/robot/talos.yaml) against a pinocchio re-measurement."""
from __future__ import annotations

import copy
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from clamber.errors import InputError
from clamber.model.robot import CONF_DIR, load_robot, robot_from_mapping
from clamber.model.types import END_EFFECTORS, HANDS

TOOL = Path(__file__).resolve().parents[2] / "tools" / "measure_robot.py"
YAML = CONF_DIR / "robot" / "talos.yaml"


def _tool():
    spec = importlib.util.spec_from_file_location("measure_robot", TOOL)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["measure_robot"] = module   # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def measure():
    return _tool()


@pytest.fixture(scope="module")
def talos(measure):
    return measure.load()


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


@pytest.fixture()
def document():
    with open(YAML) as handle:
        return yaml.safe_load(handle)


def test_load_robot(robot):
    assert robot.name == "talos"
    assert set(robot.end_effectors) == set(END_EFFECTORS)
    assert set(robot.shoulders) == set(HANDS)
    assert 0 < robot.reach.foot_distance_min < robot.reach.foot_distance_max
    low, high = robot.reach.palm_distance
    assert 0 < low < high
    for spec in robot.end_effectors.values():
        assert len(spec.size) == 2 and len(spec.link_box) == 3 and len(spec.frame_offset) == 3
        assert all(v > 0 for v in (*spec.size, *spec.link_box))
        assert spec.link_box[0] >= spec.size[0] and spec.link_box[1] >= spec.size[1]


def test_urdf_exists(robot):
    path = robot.urdf_path()
    assert path.is_file() and path.suffix == ".urdf"


def test_frames_exist(robot, talos):
    for spec in robot.end_effectors.values():
        assert talos.model.existFrame(spec.frame), spec.frame
    for frame in ("base_link", "left_sole_link", "right_sole_link"):
        assert talos.model.existFrame(frame)


def test_mass_and_heights(robot, measure, talos):
    assert robot.mass == pytest.approx(measure.mass(talos), abs=1.0)
    assert robot.torso_height == pytest.approx(measure.torso_height(talos), abs=0.01)
    assert robot.com_height == pytest.approx(measure.com_height(talos), abs=0.01)
    assert 85.0 < robot.mass < 100.0 and 0.9 < robot.torso_height < 1.1 and 0.8 < robot.com_height < 0.95


def test_shoulders(robot, measure, talos):
    for side in ("left", "right"):
        measured = measure.shoulder(talos, side)
        np.testing.assert_allclose(robot.shoulders[f"{side}_hand"], measured, atol=0.01)
    left, right = robot.shoulders["left_hand"], robot.shoulders["right_hand"]
    np.testing.assert_allclose(left, right * [1, -1, 1], atol=1e-3)   # left/right symmetric
    assert left[1] > 0.2 and left[2] > 0.2


def test_shoulder_points_follow_torso_pose(robot):
    pose = np.array([1.0, 2.0, 1.019, 0.0, 0.0, np.pi / 2])
    left = robot.shoulder_points(pose)["left_hand"]
    offset = robot.shoulders["left_hand"]
    np.testing.assert_allclose(left, [1.0 - offset[1], 2.0 + offset[0], 1.019 + offset[2]], atol=1e-9)


def test_footprints(robot, measure, talos):
    for side in ("left", "right"):
        foot, hand = measure.foot(talos, side), measure.hand(talos, side)
        ee_foot, ee_hand = robot.end_effectors[f"{side}_foot"], robot.end_effectors[f"{side}_hand"]
        assert ee_foot.frame == foot["frame"] and ee_hand.frame == hand["frame"]
        np.testing.assert_allclose(ee_foot.size, foot["size"], atol=0.01)
        np.testing.assert_allclose(ee_hand.size, hand["size"], atol=0.01)
        np.testing.assert_allclose(ee_hand.frame_offset, hand["offset"], atol=0.005)
        np.testing.assert_allclose(ee_foot.frame_offset, 0.0, atol=1e-9)
        # link boxes enclose the measured geometry, within a cm of rounding up
        assert np.all(np.asarray(ee_foot.link_box) >= foot["link_box"] - 1e-6)
        assert np.all(np.asarray(ee_foot.link_box) <= foot["link_box"] + 0.01 + 1e-6)
        assert np.all(np.asarray(ee_hand.link_box) >= hand["link_box"] - 1e-6)


def test_closed_form_reach(robot, measure, talos):
    reach = robot.reach
    assert reach.foot_distance_max == pytest.approx(measure.foot_distance_max(talos), abs=0.01)
    low, high = measure.palm_distance(talos, "left")
    assert reach.palm_distance[0] == pytest.approx(low, abs=0.01)
    assert reach.palm_distance[1] == pytest.approx(high, abs=0.01)
    assert measure.palm_distance(talos, "right") == pytest.approx((low, high), abs=1e-3)
    legs = measure.leg_dimensions(talos)
    assert reach.foot_distance_min >= legs["hip_width"] - 0.03
    assert reach.foot_distance_min >= robot.end_effectors["left_foot"].size[1]
    assert 0.1 < reach.step_height_max < legs["leg"]
    assert 0.1 < reach.com_offset_max < 1.0


def test_unknown_robot():
    with pytest.raises(InputError, match=r"unknown robot 'hrp9'.*available: \[.*'talos'"):
        load_robot("hrp9")


@pytest.mark.parametrize("path", [
    ("mass",), ("torso_height",), ("com_height",), ("urdf",), ("reach",), ("shoulders",),
    ("reach", "foot_distance_max"), ("reach", "palm_distance"), ("reach", "com_offset_max"),
    ("end_effectors", "left_hand", "frame"), ("end_effectors", "right_foot", "size"),
    ("end_effectors", "left_foot", "link_box"), ("shoulders", "right_hand"),
])
def test_missing_field(document, path):
    data = copy.deepcopy(document)
    parent = data
    for key in path[:-1]:
        parent = parent[key]
    del parent[path[-1]]
    with pytest.raises(InputError, match=rf"missing field '{path[-1]}'"):
        robot_from_mapping(data, "talos.yaml")


def test_missing_end_effector(document):
    del document["end_effectors"]["right_hand"]
    with pytest.raises(InputError, match="right_hand"):
        robot_from_mapping(document, "talos.yaml")


def test_bad_frame_offset(document):
    document["end_effectors"]["left_hand"]["frame_offset"] = [0.0, 0.1]
    with pytest.raises(InputError, match="frame_offset"):
        robot_from_mapping(document, "talos.yaml")


def test_frame_offset_optional(document):
    del document["end_effectors"]["left_hand"]["frame_offset"]
    assert robot_from_mapping(document).end_effectors["left_hand"].frame_offset == (0.0, 0.0, 0.0)
