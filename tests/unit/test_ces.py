"""Ch. IV's contact-consistent elastic strips (``motion_generator`` ``ces``) against the interpolation.

Every CES trajectory is re-checked here with plain pinocchio forward kinematics
on a model loaded independently from the URDF (contacts held, joint limits,
CoM in the static-equilibrium polygon of the contacts held) and with the
plugin's collision scene; every hand-made plan passes ``clamber validate``.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pinocchio as pin
import pytest

from clamber.app.cli import main
from clamber.formats.environment import environment_from_document
from clamber.interfaces import JointTrajectory, PlanningContext
from clamber.model.robot import load_robot
from clamber.model.types import Contact, Stance
from clamber.physics.statics import polygon_distance
from clamber.registry import build_registry
from clamber.validate import validate_plan
from clamber_kinematics.ces import pelvis_yaw
from clamber_kinematics.collision import CollisionScene
from clamber_kinematics.model import load_body
from clamber_kinematics.planfile import plan_sequence
from clamber_kinematics.stances import heading_of
from tests.unit.test_kinematics_plans import environment_document, plan_document, walk, write_plan

REGISTRY = build_registry()
TOLERANCE_M, TOLERANCE_RAD = 1e-3, math.radians(1.0)
#: a 0.7 m stride: the left foot lands 0.7 m ahead of the right one. The interpolated swing
#: passes through a frame the leg reaches only beyond its joint limits (swing frame 15/20, near
#: touch-down); CES holds the swing path only at level 3 and lets the foot take another way.
LONG_STRIDE = [("right_foot", 0.35, -0.1), ("left_foot", 1.05, 0.1)]
SHORT_WALK = [("right_foot", 0.2, -0.1), ("left_foot", 0.4, 0.1), ("right_foot", 0.6, -0.1)]
#: the second step 1.4 m ahead of the other foot: no leg reaches it
OUT_OF_REACH = [("right_foot", 0.2, -0.1), ("left_foot", 1.6, 0.1)]


def plan(steps: Sequence[tuple[str, float, float]]) -> dict[str, Any]:
    """A valid hand-made walk on flat ground, its goal around the last stance."""
    stances, transitions = walk(steps)
    env = environment_document()
    last = stances[-1]
    mid = 0.5 * (last["left_foot"].position + last["right_foot"].position)
    env["goal"] = {"position": [float(mid[0]), float(mid[1]), 0.0], "radius": 0.3}
    return plan_document(env, stances, transitions)


def generate(document: dict[str, Any], name: str, **options: Any) -> tuple[JointTrajectory, list[Stance], Any]:
    env = environment_from_document(document["environment"]["document"])
    stances, actions = plan_sequence(document, env)
    generator = REGISTRY.build("motion_generator", {"name": name, **options}, PlanningContext(env, load_robot(), 0))
    return generator.generate(stances, actions), stances, env


@pytest.fixture(scope="module")
def fk():  # type: ignore[no-untyped-def]
    robot = load_robot("talos")
    model = pin.buildModelFromUrdf(str(robot.urdf_path()), pin.JointModelFreeFlyer())
    return robot, model, model.createData()


def _angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def check_every_frame(fk, result: JointTrajectory, stances: Sequence[Stance], env: Any) -> None:  # type: ignore[no-untyped-def]
    """Each frame: joints in limits, its contacts on their poses, CoM in their polygon, no collision, the pelvis
    within 30° of the heading."""
    robot, model, data = fk
    context = PlanningContext(env, robot, 0)
    scene = CollisionScene(load_body(robot), env)
    lower, upper = np.asarray(model.lowerPositionLimit)[7:], np.asarray(model.upperPositionLimit)[7:]
    for t, q in enumerate(result.q):
        assert np.all(q[7:] >= lower - 1e-9) and np.all(q[7:] <= upper + 1e-9), t
        k = max(result.transition[t], 0)
        held = Stance({ee: stances[k][ee] for ee in result.in_contact[t]})
        pin.framesForwardKinematics(model, data, q)
        for contact in held:
            spec = robot.end_effectors[contact.end_effector]
            placement = data.oMf[model.getFrameId(spec.frame)]
            position = placement.translation + placement.rotation @ np.asarray(spec.frame_offset)
            cos = (np.trace(placement.rotation.T @ contact.rotation) - 1.0) / 2.0
            assert np.linalg.norm(position - contact.position) <= TOLERANCE_M, (t, contact.end_effector)
            assert math.acos(np.clip(cos, -1.0, 1.0)) <= TOLERANCE_RAD, (t, contact.end_effector)
        com = pin.centerOfMass(model, data, q)
        assert polygon_distance(context.support_polygons(held), com[:2]) <= 2e-3, t
        assert scene.check(q) is None, t
        # within 30° of the heading, which turns from stance k's to stance k + 1's during transition k
        before = heading_of(stances[k])
        after = heading_of(stances[min(k + 1, len(stances) - 1)])
        turn = abs(_angle(after - before))
        assert abs(_angle(pelvis_yaw(q) - before)) <= math.radians(30.0) + turn + 1e-9, t
    assert len(result.in_contact[-1]) + 1 == len(stances[-1])   # the last frame: the touch-down


@pytest.mark.parametrize("steps", [SHORT_WALK, LONG_STRIDE])
def test_hand_made_plans_are_valid(steps) -> None:  # type: ignore[no-untyped-def]
    assert validate_plan(plan(steps)).ok


def test_the_validator_rejects_the_stride_out_of_reach() -> None:
    report = validate_plan(plan(OUT_OF_REACH))
    assert not report.ok and "foot_distance_max" in str(report.violations[0])


def test_ces_moves_a_short_flat_walk(fk) -> None:  # type: ignore[no-untyped-def]
    result, stances, env = generate(plan(SHORT_WALK), "ces")
    assert result.status == "ok", result.message
    assert result.transition[0] == -1 and result.transition[-1] == 2
    check_every_frame(fk, result, stances, env)


def test_ces_repairs_a_stride_the_interpolation_cannot_move(fk) -> None:  # type: ignore[no-untyped-def]
    document = plan(LONG_STRIDE)
    interpolated, _, _ = generate(document, "interpolation")
    assert interpolated.status == "failed"
    assert (interpolated.failed_transition, interpolated.reason) == (1, "joint_limits")
    result, stances, env = generate(document, "ces")
    assert result.status == "ok", result.message
    check_every_frame(fk, result, stances, env)


def test_ces_fails_a_contact_out_of_reach() -> None:
    result, _, _ = generate(plan(OUT_OF_REACH), "ces")
    assert result.status == "failed" and result.failed_transition == 1
    assert result.reason in ("ik", "joint_limits", "balance", "env_collision", "self_collision", "yaw")
    assert "transition 1 (left_foot move)" in result.message


def test_motion_command_methods(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = write_plan(tmp_path / "stride.json", plan(LONG_STRIDE))
    assert main(["motion", str(path), f"out={tmp_path / 'interpolated.json'}"]) == 1
    assert json.loads((tmp_path / "interpolated.json").read_text())["stats"]["motion"]["method"] == "interpolation"
    assert main(["motion", str(path), f"out={tmp_path / 'ces.json'}", "method=ces", "iterations=20"]) == 0
    written = json.loads((tmp_path / "ces.json").read_text())
    assert written["stats"]["motion"]["status"] == "ok" and written["stats"]["motion"]["method"] == "ces"
    assert len(written["trajectory"]["q"]) == written["stats"]["motion"]["frames"]
    assert validate_plan(written).ok
    capsys.readouterr()
    assert main(["motion", str(path), "method=spline"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("clamber: error: motion.method='spline': unknown motion generator; available: ")
    assert {"ces", "interpolation"} <= set(err.split("available: ")[1].split(", ")) and "\n" not in err
    assert main(["motion", str(path), "method=interpolation", "iterations=3"]) == 2   # a CES option
    assert main(["motion", str(path), "method=ces", "step=2"]) == 2                   # out of range


def test_plan_motion_option_names_a_method() -> None:
    """``clamber plan motion={method: ces, ...}`` is checked before planning, like every other option."""
    from clamber.app.cli import compose
    from clamber.errors import InputError

    cfg, _ = compose(["motion={method: ces, iterations: 5}"])
    assert cfg.motion.method == "ces"
    with pytest.raises(InputError, match="motion.method='spline': unknown motion generator; available: "):
        compose(["motion={method: spline}"])
    with pytest.raises(InputError, match="motion_generator.step must be ≤ 1, got 3"):
        compose(["motion={method: ces, step: 3}"])


@pytest.mark.parametrize("name", ["ces", "interpolation"])
def test_a_deadline_stops_the_motion_within_one_step(name: str) -> None:
    """A deadline that passes during the generation ends it as ``failed``/``time_limit`` at a transition of
    the walk, where the same walk without one is ``ok``."""
    import time

    from clamber.interfaces import TIME_LIMIT

    document = plan(SHORT_WALK)
    env = environment_from_document(document["environment"]["document"])
    stances, actions = plan_sequence(document, env)
    generator = REGISTRY.build("motion_generator", {"name": name}, PlanningContext(env, load_robot(), 0))
    started = time.monotonic()
    full = generator.generate(stances, actions)
    whole = time.monotonic() - started
    assert full.status == "ok", full.message
    started = time.monotonic()
    stopped = generator.generate(stances, actions, deadline=started + 0.3 * whole)
    assert stopped.status == "failed" and stopped.reason == TIME_LIMIT, (stopped.status, stopped.reason)
    assert 0 <= stopped.failed_transition < len(actions)


#: a right-foot step of a kinematics-checked PFS plan on ``random_surfaces`` seed 100095 (a tuning seed,
#: transition 11): the left foot on a surface tilted some 25°, the right foot swinging past it. The
#: interpolated swing knocks the knees together (swing frame 9/20); CES keeps them apart.
KNEES_START = {"left_foot": ([3.190815105770326, -0.4089978946309183, 0.002330512131878959],
                             [0.2007495116360883, 0.04116412006137479, 0.16412501962026022, 0.9649187150905998], 22),
               "right_foot": ([2.788125384231032, -0.582897256810904, 0.06487776043047339],
                              [-0.04217586439305118, 0.15092866764138055, -0.0008999647037621177, 0.9876441281201588],
                              19)}
KNEES_STEP = ([3.6279371479142797, -0.3900159953963386, 0.0], [0.0, 0.0, 0.3376599659967226, 0.9412681591146553], 30)


def knees_plan() -> dict[str, Any]:
    """The one-step plan of :data:`KNEES_START` → :data:`KNEES_STEP` in its environment (start: the first
    stance, goal: the step)."""
    from clamber.scenes.rubble import random_surfaces
    from tests.unit.test_kinematics_plans import plan_document

    env = random_surfaces(100095)
    env["start"] = {ee: {"position": p, "quaternion": q} for ee, (p, q, _) in KNEES_START.items()}
    env["goal"] = {"position": KNEES_STEP[0], "radius": 0.3}
    first = Stance({ee: Contact.from_quaternion(ee, p, q, s) for ee, (p, q, s) in KNEES_START.items()})
    second = Stance({**{c.end_effector: c for c in first}, "right_foot": Contact.from_quaternion("right_foot", *KNEES_STEP)})
    return plan_document(env, [first, second], [{"end_effector": "right_foot", "type": "move",
                                                 "cost": {"total": 1.0, "terms": {}}}])


def test_ces_keeps_the_knees_apart_where_the_interpolation_knocks_them(fk) -> None:  # type: ignore[no-untyped-def]
    """Self-collision avoidance between the legs during a swing: a constraint at the hulls' closest points
    (``SelfAvoidance``); the strip's former pushes at the links' origins left this swing in collision."""
    document = knees_plan()
    assert validate_plan(document).ok
    interpolated, _, _ = generate(document, "interpolation")
    assert (interpolated.status, interpolated.failed_transition, interpolated.reason) == ("failed", 0, "self_collision")
    assert "leg_left_4_link_0 with leg_right_4_link_0" in interpolated.message
    result, stances, env = generate(document, "ces")
    assert result.status == "ok", result.message
    check_every_frame(fk, result, stances, env)
