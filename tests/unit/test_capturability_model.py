"""The shipped Talos capturability classifiers (model ``learned``) against the optimiser, and their inputs."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.errors import ModelFileError
from clamber.interfaces import PlanningContext
from clamber.interfaces.capturability_model import CaptureOption, CaptureQueries
from clamber.model.robot import load_robot
from clamber.model.types import Contact, Stance
from clamber.scenes import load_scene
from clamber_capturability.datagen import TEST_SEEDS, label_shard
from clamber_capturability.features import DIMENSIONS, duplicate_wrapped, encode
from clamber_capturability.labels import capture_feasible
from clamber_capturability.model import LearnedCapturability

ROBOT = load_robot("talos")
M = ROBOT.mass


@pytest.fixture(scope="module")
def model() -> LearnedCapturability:
    context = PlanningContext(load_scene("walk_flat_with_wall", 0), ROBOT, 0)
    return LearnedCapturability(LearnedCapturability.Config(), context)


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _one_foot(velocity: list[float], foot: str = "right_foot", yaw: float = 0.0,
              at: tuple[float, float] = (0.0, -0.1)) -> CaptureQueries:
    contact = Contact(foot, np.array([at[0], at[1], 0.0]), _rz(yaw), 0)
    return CaptureQueries([Stance({foot: contact})], np.array([0]), [None],
                          np.array([[at[0], at[1], ROBOT.com_height]]), M * np.array([velocity], dtype=float),
                          np.zeros((1, 3)))


def test_classifier_and_optimiser_agree_standing_still_and_pushed_3_m_s(model: LearnedCapturability) -> None:
    still, pushed = _one_foot([0.0, 0.0, 0.0]), _one_foot([3.0, 0.0, 0.0])
    assert capture_feasible(still, ROBOT).tolist() == [True]
    assert capture_feasible(pushed, ROBOT).tolist() == [False]
    assert model.probability(still)[0] > 0.5
    assert model.probability(pushed)[0] < 0.5
    assert model.capturable(still).tolist() == [True] and model.capturable(pushed).tolist() == [False]


def test_one_forward_pass_per_option_present(model: LearnedCapturability) -> None:
    left = Contact("left_foot", np.array([0.2, 0.15, 0.0]), np.eye(3), 0)
    standing = Stance({"right_foot": Contact("right_foot", np.array([0.0, -0.1, 0.0]), np.eye(3), 0)})
    options = [0, 1, 0, 1, 1]
    queries = CaptureQueries([standing] * 5, np.array(options), [None if o == 0 else left for o in options],
                             np.tile([0.0, -0.1, ROBOT.com_height], (5, 1)), np.zeros((5, 3)), np.zeros((5, 3)))
    before = model.calls
    p = model.probability(queries)
    assert model.calls - before == 2 and p.shape == (5,)
    assert p[0] == p[2] and p[1] == p[3] == p[4]


def test_the_inputs_are_in_the_standing_foot_frame_and_mirrored(model: LearnedCapturability) -> None:
    """Moving and turning the whole scene leaves the inputs unchanged; the mirror image on the left foot too."""
    base = encode(_one_foot([0.3, 0.2, 0.0]))[CaptureOption.ZERO_STEP][1]
    yaw = 1.1
    turned = _one_foot([0.0, 0.0, 0.0], yaw=yaw, at=(2.0, -3.0))
    turned = CaptureQueries(turned.standing, turned.option, turned.capture, turned.com,
                            (M * _rz(yaw) @ np.array([0.3, 0.2, 0.0]))[None], turned.angular_momentum)
    mirror = _one_foot([0.3, -0.2, 0.0], foot="left_foot", at=(0.0, 0.1))
    assert np.allclose(encode(turned)[CaptureOption.ZERO_STEP][1], base, atol=1e-9)
    assert np.allclose(encode(mirror)[CaptureOption.ZERO_STEP][1], base, atol=1e-9)
    assert base.shape == (1, DIMENSIONS[CaptureOption.ZERO_STEP])
    assert np.allclose(model.probability(mirror), model.probability(_one_foot([0.3, 0.2, 0.0])), atol=1e-6)


def test_angles_near_pi_are_duplicated() -> None:
    x = np.zeros((3, 12))
    x[0, 3], x[1, 5], x[2, 4] = 3.0, -3.1, 1.0
    out, y = duplicate_wrapped(x, np.array([1.0, 0.0, 1.0]))
    assert out.shape == (5, 12) and y.tolist() == [1.0, 0.0, 1.0, 1.0, 0.0]
    assert out[3, 3] == pytest.approx(3.0 - 2 * math.pi) and out[4, 5] == pytest.approx(-3.1 + 2 * math.pi)


def test_an_option_that_its_contacts_contradict_is_refused(model: LearnedCapturability) -> None:
    left = Contact("left_foot", np.array([0.2, 0.15, 0.0]), np.eye(3), 0)
    standing = Stance({"right_foot": Contact("right_foot", np.array([0.0, -0.1, 0.0]), np.eye(3), 0)})
    queries = CaptureQueries([standing], np.array([2]), [left], np.array([[0.0, -0.1, 0.9]]), np.zeros((1, 3)),
                             np.zeros((1, 3)))
    with pytest.raises(ValueError, match="SAME_SIDE_PALM but its contacts make OTHER_FOOT"):
        model.probability(queries)


def test_a_models_folder_without_metadata_is_a_model_file_error(tmp_path) -> None:  # type: ignore[no-untyped-def]
    context = PlanningContext(load_scene("walk_flat_with_wall", 0), ROBOT, 0)
    with pytest.raises(ModelFileError, match="no metadata.json"):
        LearnedCapturability(LearnedCapturability.Config(models=str(tmp_path)), context)


def test_shipped_models_beat_the_majority_class_on_fresh_held_out_data(model: LearnedCapturability) -> None:
    """48 problems from a reserved seed, labelled here by the optimiser (12 per option)."""
    rng = np.random.default_rng(np.random.SeedSequence([TEST_SEEDS.stop - 1, 0]))
    arrays, _ = label_shard(rng, 48, ROBOT)
    correct = majority = 0
    for c in CaptureOption:
        x, y = arrays[f"x_{int(c)}"], arrays[f"y_{int(c)}"].astype(bool)
        predicted = model.networks[c].probability(x) >= 0.5
        correct += int(np.sum(predicted == y))
        majority += max(int(y.sum()), int((~y).sum()))
    assert correct > majority
