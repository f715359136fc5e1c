"""Capture labels by the core's centroidal optimiser (§7.3, §7.5) and the §7.5 sampler."""
from __future__ import annotations

import numpy as np
import pytest

from clamber.errors import InputError
from clamber.interfaces.capturability_model import CaptureOption, CaptureQueries
from clamber.model.robot import load_robot
from clamber.model.types import Contact, Stance
from clamber.physics.centroidal import CentroidalProblem, Phase, contact_specs
from clamber_capturability.datagen import TEST_SEEDS, check_split
from clamber_capturability.labels import ANGULAR_TOLERANCE, capture_feasible, capture_problems
from clamber_capturability.sampling import SamplerSettings, sample_capture

ROBOT = load_robot("talos")
M = ROBOT.mass
FOOT = Contact("right_foot", np.array([0.0, -0.1, 0.0]), np.eye(3), 0)
STANDING = Stance({"right_foot": FOOT})
LEFT = Contact("left_foot", np.array([0.2, 0.15, 0.0]), np.eye(3), 0)
COM = np.array([0.0, -0.1, ROBOT.com_height])


def _queries(velocity: list[float], options: list[CaptureOption]) -> CaptureQueries:
    n = len(options)
    return CaptureQueries([STANDING] * n, np.array([int(o) for o in options]),
                          [None if o == CaptureOption.ZERO_STEP else LEFT for o in options], np.tile(COM, (n, 1)),
                          np.tile(M * np.array(velocity), (n, 1)), np.zeros((n, 3)))


def test_standing_still_is_zero_step_capturable_and_a_3_m_s_push_is_not() -> None:
    still = capture_feasible(_queries([0.0, 0.0, 0.0], [CaptureOption.ZERO_STEP]), ROBOT)
    pushed = capture_feasible(_queries([3.0, 0.0, 0.0], [CaptureOption.ZERO_STEP]), ROBOT)
    assert still.tolist() == [True] and pushed.tolist() == [False]


def test_a_step_captures_a_push_one_foot_cannot() -> None:
    """1.5 m/s forward on one foot: not zero-step capturable, one step of the other foot captures it."""
    out = capture_feasible(_queries([1.5, 0.0, 0.0], [CaptureOption.ZERO_STEP, CaptureOption.OTHER_FOOT]), ROBOT)
    assert out.tolist() == [False, True]


def test_any_swing_duration_counts() -> None:
    """2.2 m/s forward, 0.5 m/s left: a 0.2 s swing fails, a 0.4 s one captures it; the default durations succeed."""
    queries = _queries([2.2, 0.5, 0.0], [CaptureOption.OTHER_FOOT])
    assert capture_feasible(queries, ROBOT, swing_durations=(0.2,)).tolist() == [False]
    assert capture_feasible(queries, ROBOT, swing_durations=(0.4,)).tolist() == [True]
    assert capture_feasible(queries, ROBOT).tolist() == [True]


def test_a_capture_ends_at_rest() -> None:
    """The solved capture motion has l = k = 0 at its last two samples (the last step in static equilibrium)."""
    problem = next(capture_problems(STANDING, None, COM, M * np.array([0.4, 0.0, 0.0]), np.zeros(3), ROBOT))
    result = problem.solve()
    assert result.feasible
    assert np.allclose(result.lmom[-2:], 0.0, atol=1e-6)
    assert np.all(np.linalg.norm(result.amom[-2:], axis=1) <= ANGULAR_TOLERANCE)
    assert np.allclose(result.com[-1], result.com[-2], atol=1e-9)


def test_initial_angular_momentum_is_honoured() -> None:
    """k₀ is the first angular-momentum sample; default problems (no k₀) keep starting at zero."""
    held = contact_specs(STANDING, ROBOT)
    k0 = np.array([0.0, 5.0, 0.0])
    centre = FOOT.position + [0.0, 0.0, ROBOT.com_height]
    given = CentroidalProblem([Phase(held, 4)], M, COM, np.zeros(3), centre, True,
                              initial_angular_momentum=k0).solve()
    default = CentroidalProblem([Phase(held, 4)], M, COM, np.zeros(3), centre, True).solve()
    assert np.allclose(given.amom[0], k0) and np.allclose(default.amom[0], 0.0)


def test_option_without_capture_contact_is_refused() -> None:
    with pytest.raises(ValueError, match="capture contact"):
        CaptureQueries([STANDING], np.array([1]), [None], COM[None], np.zeros((1, 3)), np.zeros((1, 3)))


@pytest.mark.parametrize("option", list(CaptureOption))
def test_samples_respect_the_section_7_5_ranges(option: CaptureOption) -> None:
    rng = np.random.default_rng(4)
    settings = SamplerSettings()
    for _ in range(40):
        sample = sample_capture(rng, option, ROBOT, settings)
        tilt = np.degrees(np.arccos(sample.standing.rotation[2, 2]))
        assert tilt <= 25.0 + 1e-9 and abs(sample.standing.position[2]) <= 0.1
        l = sample.linear_momentum
        assert np.linalg.norm(l) <= settings.momentum_max[option] * M + 1e-9
        elevation = np.degrees(np.arcsin(l[2] / max(np.linalg.norm(l), 1e-12)))
        assert abs(elevation) <= 45.0 + 1e-9
        assert (sample.capture is None) == (option == CaptureOption.ZERO_STEP)
        if option in (CaptureOption.SAME_SIDE_PALM, CaptureOption.OPPOSITE_SIDE_PALM):
            assert sample.capture.end_effector.endswith("hand")
            assert abs(sample.capture.rotation[2, 2]) < np.sin(np.radians(20.0)) + 1e-9   # a wall, tilt ≤ 20°
        assert np.linalg.norm(sample.com - sample.standing.position - [0.0, 0.0, 0.24]) <= 0.8 + 1e-9


def test_held_out_seeds_are_reserved() -> None:
    check_split(TEST_SEEDS.start, "test")
    check_split(3, "train")
    with pytest.raises(InputError, match="reserved seeds 900000..900999"):
        check_split(TEST_SEEDS.start + 5, "train")
    with pytest.raises(InputError, match="split=test"):
        check_split(3, "test")
