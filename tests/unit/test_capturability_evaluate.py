"""``clamber evaluate capturability``: Monte-Carlo P_success with the optimiser as ground truth (§7.8)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from clamber.errors import InputError
from clamber.formats.environment import environment_from_document
from clamber.formats.plan import plan_document
from clamber.interfaces import PlanOutcome, PlanStep
from clamber.model.robot import load_robot
from clamber.model.types import Action, ActionType, Contact, State, Transition
from clamber.validate import validate_plan
from clamber_capturability.evaluate import evaluate_plan, main, timeline, wilson

ROBOT = load_robot("talos")


def environment(push_y: float, region_center: list[float]):
    """Flat ground, the goal where the plan ends, one disturbance region with one push m·[0, push_y, 0]."""
    return environment_from_document({
        "format": "clamber.environment/1", "name": "pushed_floor", "friction": 0.5,
        "surfaces": [{"vertices": [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], "kind": "ground"}],
        "start": {"left_foot": {"position": [0, 0.1, 0], "quaternion": [0, 0, 0, 1]},
                  "right_foot": {"position": [0, -0.1, 0], "quaternion": [0, 0, 0, 1]}},
        "goal": {"position": [0.1, 0, 0], "radius": 0.2},
        "disturbances": [{"region": {"center": region_center, "size": [1.5, 1.5, 2.0]},
                          "samples": [[0.0, push_y * ROBOT.mass, 0.0]], "probability": 0.01}],
    })


def stepping_plan(env) -> dict:
    """Two steps of 0.1 m, right foot then left: the robot all but stands still. Validated."""
    state = State(env.start)
    stances, steps = [env.start], []
    for foot in ("right_foot", "left_foot"):
        old = state.stance[foot]
        new = Contact(foot, old.position + np.array([0.1, 0.0, 0.0]), old.rotation, old.surface)
        child = State(state.stance.replace(new), foot)
        steps.append(PlanStep(Transition(state, Action(foot, ActionType.MOVE), child), {"distance": 0.1}))
        stances.append(child.stance)
        state = child
    document = plan_document(PlanOutcome("success", "", stances, steps, [], {}), env, ROBOT, {})
    assert validate_plan(document, env, ROBOT).ok
    return document


def test_a_plan_in_a_disturbance_free_region_succeeds_with_probability_one():
    env = environment(3.0, [5.0, 0.0, 1.0])   # the pushes are 5 m away
    report = evaluate_plan(stepping_plan(env), env, ROBOT, samples=2000)
    assert report["p_success"] == 1.0 and report["monte_carlo"]["p_success"] == 1.0
    assert report["steps"] == 20 and report["disturbed_steps"] == 0 and report["failed_pairs"] == []


def test_gentle_pushes_are_captured_without_a_step():
    env = environment(0.05, [0.0, 0.0, 1.0])
    report = evaluate_plan(stepping_plan(env), env, ROBOT, samples=2000)
    assert report["pairs"]["swing"] == {"failed": 0, "total": 8}
    assert report["pairs"]["double_support"] == {"failed": 0, "total": 12}
    assert report["p_success"] == 1.0


def test_failed_pairs_set_p_success_and_the_monte_carlo_interval_holds_it():
    env = environment(3.0, [0.0, 0.0, 1.0])   # 3 m/s sideways: beyond zero-step capture on one foot
    report = evaluate_plan(stepping_plan(env), env, ROBOT, samples=20000, seed=1, capture_poses=1)
    failed = report["failed_pairs"]
    assert report["pairs"]["swing"]["failed"] >= 1
    assert len(failed) == sum(c["failed"] for c in report["pairs"].values())
    assert report["p_success"] == pytest.approx(0.99 ** len(failed), rel=1e-12)   # one push per window, 1 %
    low, high = report["monte_carlo"]["ci95"]
    assert low <= report["p_success"] <= high
    assert all(pair["disturbance"] == [0.0, pytest.approx(3.0 * ROBOT.mass), 0.0] for pair in failed)


def test_the_timeline_is_four_swing_and_six_double_support_steps_per_transition():
    env = environment(0.0, [5.0, 0.0, 1.0])
    document = stepping_plan(env)
    from clamber.formats.plan_reader import plan_stances
    from clamber.model.types import Stance

    stances = [Stance(c) for c in plan_stances(document)]
    steps = timeline(stances, [(t["end_effector"], ActionType(t["type"])) for t in document["transitions"]], ROBOT)
    assert [s.phase for s in steps] == (["swing"] * 4 + ["double_support"] * 6) * 2
    assert [round(s.time_s, 6) for s in steps] == [round(0.1 * k, 6) for k in range(20)]
    # the swing stands on the other foot, its CoM starts over it (§7.7, "over the support")
    assert steps[0].held.end_effectors == ("left_foot",)
    np.testing.assert_allclose(steps[0].com, [0.0, 0.1, ROBOT.com_height])


def test_wilson_interval():
    assert wilson(0, 100)[0] == 0.0 and wilson(100, 100)[1] == 1.0
    low, high = wilson(50, 100)
    assert low == pytest.approx(0.4038, abs=1e-4) and high == pytest.approx(0.5962, abs=1e-4)


def test_command_json_report_and_bad_input(tmp_path, capsys):
    env = environment(3.0, [5.0, 0.0, 1.0])
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(stepping_plan(env)))
    out = tmp_path / "report.json"
    assert main([str(path), "samples=100", f"json={out}"]) == 0
    report = json.loads(out.read_text())
    assert report["p_success"] == 1.0 and report["monte_carlo"]["samples"] == 100
    assert "P_success 100.00 %" in capsys.readouterr().out
    for args, named in (([str(tmp_path / "missing.json")], "missing.json"), ([str(path), "samples=0"], "samples"),
                        ([str(path), "env=nowhere.yaml"], "nowhere.yaml"), ([], "usage")):
        with pytest.raises(InputError) as raised:
            main(args)
        assert named in str(raised.value)
    from clamber.app.cli import main as clamber

    capsys.readouterr()
    assert clamber(["evaluate", "capturability", str(tmp_path / "missing.json")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("clamber: error:") and "missing.json" in line


def test_an_angular_momentum_bound_only_removes_captures():
    env = environment(0.8, [0.0, 0.0, 1.0])   # m·0.8 m/s: captured with a centroidal flywheel, not within 20
    report = evaluate_plan(stepping_plan(env), env, ROBOT, samples=1000, capture_poses=1, angular_limit=20.0)
    bounded = report["bounded"]
    assert bounded["angular_limit"] == 20.0
    loose = {(p["transition"], p["time_s"]) for p in report["failed_pairs"]}
    strict = {(p["transition"], p["time_s"]) for p in bounded["failed_pairs"]}
    assert loose <= strict and len(strict) > len(loose)
    assert bounded["p_success"] == pytest.approx(0.99 ** len(strict), rel=1e-12)
    assert bounded["p_success"] < report["p_success"]



#: m/s sideways: beyond zero-step capture on one foot here, within reach of a capture step
PUSH = 1.5


def test_a_push_beyond_zero_step_capture_is_rejected_by_a_capture_step():
    from clamber.interfaces.capturability_model import CaptureOption, CaptureQueries
    from clamber.model.types import Stance
    from clamber_capturability.evaluate import capture_candidates
    from clamber_capturability.labels import capture_feasible

    env = environment(-PUSH, [0.0, 0.0, 1.0])   # towards the swing (right) foot while standing on the left one
    document = stepping_plan(env)
    from clamber.formats.plan_reader import plan_stances

    stances = [Stance(c) for c in plan_stances(document)]
    steps = timeline(stances, [(t["end_effector"], ActionType(t["type"])) for t in document["transitions"]], ROBOT)
    first = steps[0]                           # the first swing sample: standing on the left foot alone
    push = first.momentum + np.array([0.0, -PUSH * ROBOT.mass, 0.0])
    zero = CaptureQueries([first.held], np.array([CaptureOption.ZERO_STEP]), [None], first.com[None], push[None],
                          np.zeros((1, 3)))
    assert not capture_feasible(zero, ROBOT, env)[0]        # no capture without a step
    report = evaluate_plan(document, env, ROBOT, samples=1000, capture_poses=3)
    assert all(p["time_s"] != 0.0 for p in report["failed_pairs"])   # ... but a capture step rejects it
    assert report["pairs"]["swing"]["failed"] < report["pairs"]["swing"]["total"]
    from clamber.model.types import FEET

    assert any(contact.end_effector in FEET for _, contact in capture_candidates(first, _poses(env)))


def _poses(env):
    from clamber.interfaces import PlanningContext
    from clamber.registry import build_registry
    from clamber_capturability.cost import CapturabilityCostConfig, CapturePoses

    context = PlanningContext(env, ROBOT, 0, strategies=build_registry())
    return CapturePoses(context, dict(CapturabilityCostConfig().capture_transition))
