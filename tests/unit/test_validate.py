"""Tests of clamber.validate: the SPEC §4 examples and one mutation per check."""
from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from clamber.errors import InputError
from clamber.formats.environment import environment_from_document, load_environment
from clamber.model.robot import load_robot
from clamber.model.types import Contact, Stance
from clamber.validate import link_collisions, load_plan_document, validate_plan

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples" / "formats"
M = 90.0           # robot.mass of the example plans
G = 9.81



@pytest.fixture(scope="module")
def walk_flat_document() -> dict:
    return load_plan_document(EXAMPLES / "walk_flat.plan.json")


@pytest.fixture
def plan(walk_flat_document) -> dict:
    return copy.deepcopy(walk_flat_document)


def failed(report) -> set[str]:
    return {v.check for v in report.violations}


def first(report, check):
    return next(v for v in report.violations if v.check == check)


def truncate(plan: dict, stances: list[dict], transitions: list[dict], status: str = "no_plan") -> dict:
    """``plan`` with other stances/transitions; ``no_plan`` so the goal and solution cost are not checked."""
    plan["stances"] = stances
    plan["transitions"] = transitions
    plan["status"] = status
    return plan


def foot(x: float, y: float, z: float = 0.0) -> dict:
    return {"position": [x, y, z], "quaternion": [0, 0, 0, 1], "surface": 0}


def move(ee: str) -> dict:
    return {"end_effector": ee, "type": "move", "cost": {"total": 1.0}}


# --------------------------------------------------------------------------- SPEC §4 examples


@pytest.mark.parametrize("name", ["walk_flat.plan.json", "palm_on_wall.plan.json"])
def test_valid_examples_pass(name):
    report = validate_plan(load_plan_document(EXAMPLES / name), source=name)
    assert report.ok, report.summary()
    assert report.summary() == ""
    for check in ("structure", "start", "goal", "contact", "footprint", "normal", "transition",
                  "alternation", "balance", "cost", "collision"):
        assert report.checked.get(check, 0) > 0, check


def test_floating_foot_fails_naming_stance_and_end_effector():
    report = validate_plan(load_plan_document(EXAMPLES / "floating_foot.invalid.plan.json"))
    assert not report.ok
    assert failed(report) == {"contact"}
    lines = report.summary().splitlines()
    assert any("stance 3" in line and "left_foot" in line for line in lines), lines
    assert lines[0] == "stance 3, left_foot: contact 0.100 m above surface 0 (tolerance 0.005 m)"
    v = report.violations[0]
    assert (v.stance, v.end_effector, v.transition) == (3, "left_foot", None)


def test_given_environment_same_and_different_sha(plan):
    env = load_environment(EXAMPLES / "walk_flat_with_wall.yaml")
    assert validate_plan(plan, environment=env).ok
    plan["environment"]["sha256"] = "0" * 64
    report = validate_plan(plan, environment=env)
    assert failed(report) == {"environment"}
    assert "environment sha256 differs" in report.summary()


# --------------------------------------------------------------------------- InputError


def test_non_unit_quaternion_is_input_error(plan):
    plan["stances"][2]["contacts"]["left_foot"]["quaternion"] = [0, 0, 0, 1.1]
    with pytest.raises(InputError, match=r"stances\[2\]\.contacts\.left_foot\.quaternion"):
        validate_plan(plan)


@pytest.mark.parametrize("fmt", ["clamber.plan/2", None])
def test_unknown_or_missing_format_is_input_error(plan, fmt):
    if fmt is None:
        del plan["format"]
    else:
        plan["format"] = fmt
    with pytest.raises(InputError, match="format"):
        validate_plan(plan)


def test_load_plan_document_errors_name_file_and_field(tmp_path):
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    with pytest.raises(InputError, match="broken.json.*not valid JSON"):
        load_plan_document(broken)
    with pytest.raises(InputError, match="missing.json"):
        load_plan_document(tmp_path / "missing.json")
    document = json.loads((EXAMPLES / "walk_flat.plan.json").read_text())
    document["stances"][1]["contacts"]["right_foot"]["position"][0] = math.nan
    nan_file = tmp_path / "nan.json"
    nan_file.write_text(json.dumps(document))
    with pytest.raises(InputError, match=r"nan.json.*stances\[1\]\.contacts\.right_foot\.position\[0\]"):
        load_plan_document(nan_file)
    document["stances"][1]["contacts"]["right_foot"]["position"] = [0, 0]
    nan_file.write_text(json.dumps(document))
    with pytest.raises(InputError, match=r"stances\[1\]\.contacts\.right_foot\.position must be a list of 3"):
        load_plan_document(nan_file)


def test_invalid_embedded_environment_and_unknown_robot_are_input_errors(plan):
    bad_env = copy.deepcopy(plan)
    bad_env["environment"]["document"]["friction"] = -1
    with pytest.raises(InputError, match="environment.document.*friction"):
        validate_plan(bad_env)
    plan["robot"]["name"] = "no_such_robot"
    with pytest.raises(InputError, match="robot.name.*no_such_robot"):
        validate_plan(plan)


# --------------------------------------------------------------------------- structure / start / goal


def test_stance_with_one_foot(plan):
    s0, s1 = plan["stances"][0], copy.deepcopy(plan["stances"][1])
    del s1["contacts"]["right_foot"]
    report = validate_plan(truncate(plan, [s0, s1], [move("left_foot")]))
    assert "structure" in failed(report)
    v = first(report, "structure")
    assert (v.stance, v.end_effector) == (1, "right_foot")


def test_transition_count_and_status(plan):
    plan["transitions"].pop()
    plan["status"] = "done"
    report = validate_plan(plan)
    messages = [v.message for v in report.violations if v.check == "structure"]
    assert any("5 transitions for 7 stances" in m for m in messages)
    assert any("status 'done'" in m for m in messages)


def test_start_stance_differs(plan):
    for stance in plan["stances"][:2]:          # the right foot only moves in transition 1
        stance["contacts"]["right_foot"]["position"] = [0.005, -0.1, 0]
    report = validate_plan(plan)
    assert failed(report) == {"start"}
    v = first(report, "start")
    assert (v.stance, v.end_effector) == (0, "right_foot")


def test_goal_not_reached_with_status_success(plan):
    plan["stances"].pop()
    plan["transitions"].pop()
    plan["solutions"][-1]["cost"] = 5.0
    report = validate_plan(plan)
    assert failed(report) == {"goal"}
    assert first(report, "goal").stance == 5
    plan["status"] = "timeout"
    assert validate_plan(plan).ok


# --------------------------------------------------------------------------- contacts


def test_foot_off_the_polygon(plan):
    plan["stances"][1]["contacts"]["left_foot"]["position"] = [0.2, 0.95, 0]   # ground ends at y = 1
    report = validate_plan(plan)
    assert "footprint" in failed(report)
    v = first(report, "footprint")
    assert (v.stance, v.end_effector) == (1, "left_foot")
    assert "0.015 m out of surface 0" in v.message


def test_contact_normal_and_surface_index(plan):
    tilted = [math.sin(0.05 / 2), 0, 0, math.cos(0.05 / 2)]       # 0.05 rad ≈ 2.9° about x
    plan["stances"][1]["contacts"]["left_foot"]["quaternion"] = tilted
    plan["stances"][2]["contacts"]["left_foot"]["quaternion"] = tilted
    plan["stances"][3]["contacts"]["right_foot"]["surface"] = 7
    plan["stances"][4]["contacts"]["right_foot"]["surface"] = 7
    report = validate_plan(plan)
    assert {"normal", "surface"} <= failed(report)
    assert (first(report, "normal").stance, first(report, "surface").stance) == (1, 3)


# --------------------------------------------------------------------------- transitions


def test_two_end_effectors_change_at_once(plan):
    plan["stances"][1]["contacts"]["right_foot"]["position"] = [0.05, -0.1, 0]
    report = validate_plan(plan)
    assert "transition" in failed(report)
    v = first(report, "transition")
    assert v.transition == 0 and "2 end effectors change at once" in v.message


def test_same_end_effector_twice_in_a_row(plan):
    s0, s1 = plan["stances"][0], plan["stances"][1]
    s2 = {"contacts": {"left_foot": foot(0.3, 0.1), "right_foot": foot(0, -0.1)}}
    report = validate_plan(truncate(plan, [s0, s1, s2], [move("left_foot"), move("left_foot")]))
    assert failed(report) == {"alternation"}
    v = first(report, "alternation")
    assert (v.transition, v.end_effector) == (1, "left_foot")


def test_transition_type_and_end_effector_mismatch(plan):
    plan["transitions"][0]["type"] = "add"
    report = validate_plan(plan)
    assert failed(report) == {"transition"}
    assert "declared 'left_foot add'" in first(report, "transition").message
    plan["transitions"][0]["type"] = "move"
    plan["transitions"][2]["end_effector"] = "right_hand"
    report = validate_plan(plan)
    assert failed(report) == {"transition"}
    assert first(report, "transition").transition == 2


def test_palm_add_and_break_are_checked():
    palm = load_plan_document(EXAMPLES / "palm_on_wall.plan.json")
    palm["transitions"][2]["type"] = "break"
    assert failed(validate_plan(palm)) == {"transition"}


# --------------------------------------------------------------------------- balance


def test_quasi_static_stance_that_cannot_balance(plan):
    """A 0.72 m side step (within reach): at touch-down the torso point (0, -0.26) is 0.295 m from the
    left foot's footprint (y ≥ 0.035), more than com_offset_max = 0.28 m; lift-off balances."""
    s0 = plan["stances"][0]
    s1 = {"contacts": {"left_foot": foot(0, 0.1), "right_foot": foot(0, -0.62)}}
    report = validate_plan(truncate(plan, [s0, s1], [move("right_foot")]))
    assert failed(report) == {"balance"}
    (v,) = report.violations
    assert (v.stance, v.transition) == (1, 0)
    assert "touch-down" in v.message and "{left_foot}" in v.message


def test_long_step_breaks_reach_and_balance(plan):
    s0 = plan["stances"][0]
    s1 = {"contacts": {"left_foot": foot(1.2, 0.1), "right_foot": foot(0, -0.1)}}   # 1.2 m step
    report = validate_plan(truncate(plan, [s0, s1], [move("left_foot")]))
    assert failed(report) == {"balance", "reach"}
    assert first(report, "reach").stance == 1 and "foot_distance_max" in first(report, "reach").message
    assert first(report, "balance").stance == 1


# --------------------------------------------------------------------------- dynamics


def standing_dynamic_plan(plan: dict, steps: int = 6) -> dict:
    """One-stance plan at its goal, claiming dynamic balance, standing still: valid."""
    plan["environment"]["document"]["goal"]["position"] = [0, 0, 0]
    truncate(plan, [plan["stances"][0]], [], status="success")
    plan["solutions"] = []
    plan["balance"] = "dynamic"
    half = [0.0, 0.0, M * G / 2]
    plan["dynamics"] = {
        "dt": 0.1,
        "com": [[0.0, 0.0, 0.87]] * steps,
        "linear_momentum": [[0.0, 0.0, 0.0]] * steps,
        "angular_momentum": [[0.0, 0.0, 0.0]] * steps,
        "forces": {"left_foot": [list(half) for _ in range(steps)],
                   "right_foot": [list(half) for _ in range(steps)]},
        "cop": {"left_foot": [[0, 0.1, 0]] * steps, "right_foot": [[0, -0.1, 0]] * steps},
        "stance": [0] * steps,
        "in_contact": [["left_foot", "right_foot"] for _ in range(steps)],
    }
    return plan


def test_dynamic_standing_still_is_valid(plan):
    report = validate_plan(standing_dynamic_plan(plan))
    assert report.ok, report.summary()
    assert report.checked["dynamics"] > 0 and "balance" not in report.checked


def test_dynamic_force_outside_friction_cone(plan):
    plan = standing_dynamic_plan(plan)
    forces = plan["dynamics"]["forces"]
    forces["left_foot"][2][0] = 300.0        # μ·normal = 0.5 · 441 N ≈ 221 N
    forces["right_foot"][2][0] = -300.0      # net force unchanged: only the cones fail
    report = validate_plan(plan)
    assert failed(report) == {"dynamics"}
    assert {v.end_effector for v in report.violations} == {"left_foot", "right_foot"}
    assert all("friction cone" in v.message and "step 2" in v.message for v in report.violations)


def test_dynamic_force_off_contact_and_pulling(plan):
    plan = standing_dynamic_plan(plan)
    plan["dynamics"]["in_contact"][3] = ["left_foot"]            # right foot still pushes
    plan["dynamics"]["forces"]["left_foot"][4] = [0, 0, M * G + 10]
    plan["dynamics"]["forces"]["right_foot"][4] = [0, 0, -10]    # pulls on the floor
    report = validate_plan(plan)
    messages = report.summary()
    assert failed(report) == {"dynamics"}
    assert "right_foot: force 441.450 N while not in contact" in messages
    assert "normal component -10.000 N" in messages


def test_dynamic_momentum_inconsistent(plan):
    plan = standing_dynamic_plan(plan)
    dyn = plan["dynamics"]
    dyn["com"] = [[0.05 * t, 0.0, 0.87] for t in range(len(dyn["com"]))]    # moves at 0.5 m/s, l = 0
    report = validate_plan(plan)
    assert failed(report) == {"dynamics"}
    assert "l = M dr/dt" in report.summary()
    dyn["linear_momentum"] = [[M * 0.5, 0.0, 0.0]] * len(dyn["com"])         # now consistent
    assert validate_plan(plan).ok
    dyn["forces"]["left_foot"][1][2] += 100.0                                 # unbalanced push
    report = validate_plan(plan)
    assert "dl/dt = M g + sum of forces" in report.summary()


def test_dynamic_block_missing_or_inconsistent(plan):
    plan = standing_dynamic_plan(plan)
    cop = plan["dynamics"]["cop"]
    cop["left_foot"][1] = [0.3, 0.1, 0]                                       # far out of the sole
    assert "CoP outside the footprint" in validate_plan(plan).summary()
    plan["dynamics"]["stance"].pop()
    assert "inconsistent dynamics block" in validate_plan(plan).summary()
    del plan["dynamics"]
    report = validate_plan(plan)
    assert failed(report) == {"dynamics"} and "no dynamics block" in report.summary()


# --------------------------------------------------------------------------- cost


def test_negative_cost(plan):
    plan["transitions"][0]["cost"]["total"] = -1.0
    plan["solutions"][-1]["cost"] = 4.0
    report = validate_plan(plan)
    assert failed(report) == {"cost"}
    assert first(report, "cost").transition == 0


def test_cost_terms_and_solution_cost(plan):
    plan["transitions"][1]["cost"]["terms"] = {"distance": 0.4, "step": 0.5}
    plan["solutions"][-1]["cost"] = 7.0
    report = validate_plan(plan)
    assert failed(report) == {"cost"}
    assert {v.transition for v in report.violations} == {1, None}


# --------------------------------------------------------------------------- collisions


def test_foot_link_box_against_the_wall(plan):
    plan["stances"][1]["contacts"]["left_foot"]["position"] = [0.2, 0.56, 0]    # sole reaches y = 0.625
    report = validate_plan(plan)
    assert "collision" in failed(report)
    v = first(report, "collision")
    assert (v.stance, v.end_effector) == (1, "left_foot") and "surface 1" in v.message


def test_link_collisions_obstacles_and_links(plan):
    document = copy.deepcopy(plan["environment"]["document"])
    document["obstacles"] = [{"center": [0.5, 0.1, 0.05], "size": [0.1, 0.1, 0.1]}]
    env = environment_from_document(document)
    robot = load_robot("talos")
    identity = np.eye(3)
    clear = Stance({"left_foot": Contact("left_foot", np.array([0, 0.1, 0.0]), identity, 0),
                    "right_foot": Contact("right_foot", np.array([0, -0.1, 0.0]), identity, 0)})
    assert link_collisions(clear, env, robot) == []
    hits = link_collisions(Stance({
        "left_foot": Contact("left_foot", np.array([0.45, 0.1, 0.0]), identity, 0),
        "right_foot": Contact("right_foot", np.array([0.45, -0.0, 0.0]), identity, 0)}), env, robot)
    assert {(h.end_effector, h.kind, h.other) for h in hits} == {
        ("left_foot", "obstacle", 0), ("right_foot", "obstacle", 0), ("left_foot", "link", "right_foot")}


# --------------------------------------------------------------------------- the command on the examples


@pytest.mark.parametrize("name", ["walk_flat.plan.json", "palm_on_wall.plan.json"])
def test_clamber_validate_accepts_the_valid_examples(name, capsys):
    from clamber.app.cli import main

    assert main(["validate", str(EXAMPLES / name)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{EXAMPLES / name}: valid (")


def test_clamber_validate_rejects_floating_foot_naming_stance_and_end_effector(capsys):
    from clamber.app.cli import main

    path = EXAMPLES / "floating_foot.invalid.plan.json"
    assert main(["validate", str(path)]) == 1
    assert capsys.readouterr().out.splitlines() == [
        f"{path}: INVALID", "stance 3, left_foot: contact 0.100 m above surface 0 (tolerance 0.005 m)",
        "stance 4, left_foot: contact 0.100 m above surface 0 (tolerance 0.005 m)"]


def test_examples_are_the_shared_ones():
    """docs/examples/formats is a verbatim copy of the project's shared examples (compared where present)."""
    shared = Path(__file__).resolve().parents[3] / "shared" / "examples"
    ours = sorted(p.name for p in EXAMPLES.iterdir())
    assert ours == ["floating_foot.invalid.plan.json", "palm_on_wall.plan.json", "walk_flat.plan.json",
                    "walk_flat_with_wall.yaml"]
    if shared.is_dir():
        assert sorted(p.name for p in shared.iterdir()) == ours
        for name in ours:
            assert (EXAMPLES / name).read_bytes() == (shared / name).read_bytes(), name
