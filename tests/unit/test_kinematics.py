"""clamber_kinematics: whole-body IK checker, motion generation, bad input (Ch. III §3.3, Ch. IV §4.3).

Every solution of the plugin is re-checked here with plain pinocchio forward
kinematics on a model loaded independently from the URDF.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from clamber import testing
from clamber.app.cli import main
from clamber.errors import InputError
from clamber.model.geometry import frame_from_normal_up
from clamber.interfaces import PlanningContext
from clamber.formats.environment import environment_from_document
from clamber.model.robot import load_robot, robot_from_mapping
from clamber.physics.statics import contact_patch, polygon_distance, static_equilibrium_polygon
from clamber.model.types import Action, ActionType, Contact, Stance, State, Transition
from clamber_kinematics.checker import JOINT_CONFIGURATION, Kinematics
from clamber_kinematics.commands import add_motion
from clamber_kinematics.motion import MotionSettings
from tests.unit.test_kinematics_plans import flat_plan, wall_plan, write_plan


TOLERANCE_M, TOLERANCE_RAD = 1e-3, math.radians(1.0)


@pytest.fixture(scope="module")
def context() -> PlanningContext:
    return testing.small_context("walk_flat_with_wall")


@pytest.fixture(scope="module")
def checker(context: PlanningContext) -> Kinematics:
    return Kinematics(Kinematics.Config(), context)


@pytest.fixture(scope="module")
def fk():  # type: ignore[no-untyped-def]
    """An independent pinocchio model of the robot (free-flyer root), loaded from the URDF."""
    robot = load_robot("talos")
    model = pin.buildModelFromUrdf(str(robot.urdf_path()), pin.JointModelFreeFlyer())
    return robot, model, model.createData()


def frame_errors(fk, q: np.ndarray, contact: Contact, lift: float = 0.0) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """Position (m) and angle (rad) between an end effector's footprint frame and its (lifted) contact."""
    robot, model, data = fk
    spec = robot.end_effectors[contact.end_effector]
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[model.getFrameId(spec.frame)]
    position = placement.translation + placement.rotation @ np.asarray(spec.frame_offset)
    target = contact.position + lift * contact.rotation[:, 2]
    cos = (np.trace(placement.rotation.T @ contact.rotation) - 1.0) / 2.0
    return float(np.linalg.norm(position - target)), float(math.acos(np.clip(cos, -1.0, 1.0)))


def support_polygon(context: PlanningContext, contacts) -> np.ndarray:  # type: ignore[no-untyped-def]
    robot, surfaces = context.robot, context.environment.surfaces
    return static_equilibrium_polygon([contact_patch(c.position, c.rotation, robot.end_effectors[c.end_effector].size,
                                                     surfaces[c.surface].friction) for c in contacts])


def within_limits(model, q: np.ndarray) -> bool:  # type: ignore[no-untyped-def]
    lower, upper = np.asarray(model.lowerPositionLimit)[7:], np.asarray(model.upperPositionLimit)[7:]
    return bool(np.all(q[7:] >= lower - 1e-9) and np.all(q[7:] <= upper + 1e-9))


# --------------------------------------------------------------------------- checker


def test_start_stance_converges_and_matches_forward_kinematics(checker, context, fk) -> None:  # type: ignore[no-untyped-def]
    start = State(context.environment.start)
    solved = checker.parent_configuration(start)
    assert solved.reason is None
    q = np.asarray(start.get(JOINT_CONFIGURATION))
    assert q.shape == (fk[1].nq,)
    for contact in context.environment.start:
        position, angle = frame_errors(fk, q, contact)
        assert position <= TOLERANCE_M and angle <= TOLERANCE_RAD
    assert within_limits(fk[1], q)


def test_accepted_candidates_agree_with_forward_kinematics(checker, context, fk) -> None:  # type: ignore[no-untyped-def]
    """Support on its poses, the mover ``lift`` above its new contact, CoM where claimed and balanced."""
    robot, model, data = fk
    transitions = testing.sample_transitions(context, depth=1)
    verdicts = checker.reject(transitions)
    accepted = [t for t, v in zip(transitions, verdicts) if v is None]
    assert len(accepted) >= 5
    lift = checker.config.lift
    for t in accepted[:12]:
        q = np.asarray(t.child.get(JOINT_CONFIGURATION))
        assert within_limits(model, q)
        for contact in t.support:
            position, angle = frame_errors(fk, q, contact)
            assert position <= TOLERANCE_M and angle <= TOLERANCE_RAD, (t.action, contact.end_effector)
        if t.contact is not None:
            position, angle = frame_errors(fk, q, t.contact, lift)
            assert position <= TOLERANCE_M and angle <= TOLERANCE_RAD, t.action
        com = pin.centerOfMass(model, data, q)
        assert np.allclose(com, checker.solver.ik.com_at(q), atol=1e-6)       # the CoM the checker uses
        assert polygon_distance(support_polygon(context, t.support), com[:2]) <= 1e-3
        assert 0.5 < com[2] - min(c.position[2] for c in t.support) < 1.1     # a humanoid's CoM height


def test_unreachable_palm_is_rejected_reachable_steps_are_not(checker, context) -> None:  # type: ignore[no-untyped-def]
    env = context.environment
    start = State(env.start)
    wall = next(s for s in env.surfaces if s.kind == "wall")
    far = Contact("left_hand", np.array([2.0, wall.vertices[:, 1].mean(), 1.2]), frame_from_normal_up(wall.normal),
                  wall.index)
    unreachable = Transition(start, Action("left_hand", ActionType.ADD),
                             State(env.start.replace(far), last_moved="left_hand"))
    step = Contact.from_quaternion("left_foot", [0.2, 0.1, 0.0], [0, 0, 0, 1], 0)
    reachable = Transition(start, Action("left_foot", ActionType.MOVE),
                           State(env.start.replace(step), last_moved="left_foot"))
    verdicts = checker.reject([unreachable, reachable])
    assert verdicts[0] in ("ik", "joint_limits", "balance")
    assert verdicts[1] is None
    assert unreachable.child.get(JOINT_CONFIGURATION) is None
    assert isinstance(reachable.child.get(JOINT_CONFIGURATION), np.ndarray)


def test_checker_is_selectable_and_counts_its_rejections(tmp_path: Path) -> None:
    from clamber.app.cli import compose, run_plan

    cfg, registry = compose(["env=walk_flat_with_wall", "feasibility=[quasistatic,kinematics]",
                             f"out={tmp_path / 'plan.json'}", "plot=null", "max_expansions=15",
                             "time_limit=60", "progress=false"])
    _, document = run_plan(cfg, registry)
    rejections = document["stats"]["rejections"]
    assert set(rejections) <= set(Kinematics.reasons) | {"footprint", "reach", "collision", "balance"}
    assert any(reason in rejections for reason in ("ik", "env_collision", "self_collision", "joint_limits"))


def test_bad_frame_names_are_input_errors(context: PlanningContext) -> None:
    import yaml

    from clamber.model.robot import CONF_DIR

    data = yaml.safe_load((CONF_DIR / "robot" / "talos.yaml").read_text())
    data["end_effectors"]["left_hand"]["frame"] = "no_such_frame"
    robot = robot_from_mapping(data, "robot")
    bad = PlanningContext(context.environment, robot, 0)
    with pytest.raises(InputError, match="no_such_frame"):
        Kinematics(Kinematics.Config(), bad)


def test_cli_bad_frame_and_missing_urdf_are_one_line_errors(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    common = ["plan", "env=flat", "feasibility=[quasistatic,kinematics]", f"out={tmp_path / 'p.json'}",
              "plot=null", "progress=false", "max_expansions=2"]
    assert main(common + ["robot.end_effectors.left_foot.frame=nope_link"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "nope_link" in error[0] and "Traceback" not in error[0]
    assert main(common + [f"robot.urdf={tmp_path / 'missing.urdf'}"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "URDF not found" in error[0]


# --------------------------------------------------------------------------- motion


@pytest.fixture(scope="module")
def flat_motion():  # type: ignore[no-untyped-def]
    document = flat_plan()
    env = environment_from_document(document["environment"]["document"])
    result = add_motion(document, env, load_robot(), MotionSettings())
    return document, env, result


def test_motion_holds_limits_contacts_and_balance_in_every_frame(flat_motion, fk) -> None:  # type: ignore[no-untyped-def]
    document, env, result = flat_motion
    robot, model, data = fk
    assert document["stats"]["motion"]["status"] == "ok"
    trajectory = document["trajectory"]
    q = np.asarray(trajectory["q"])
    assert trajectory["joint_names"] == [str(n) for n in list(model.names)[2:]]
    assert q.shape == (len(trajectory["transition"]), model.nq) and trajectory["dt"] == 0.05
    assert trajectory["floating_base"]["layout"] == ["x", "y", "z", "qx", "qy", "qz", "qw"]
    assert np.allclose(np.linalg.norm(q[:, 3:7], axis=1), 1.0, atol=1e-5)
    from clamber_kinematics.planfile import plan_sequence

    stances, actions = plan_sequence(document, env)
    for t, frame in enumerate(q):
        assert within_limits(model, frame), t          # joint limits hold in every frame
        k = max(trajectory["transition"][t], 0)
        held = Stance({ee: stances[k][ee] for ee in trajectory["in_contact"][t]})
        if trajectory["transition"][t] >= 0:
            assert actions[k].end_effector not in held or held.contacts == stances[k].contacts
        for contact in held:                          # the contacts held stay put (rounded to 1e-6)
            position, angle = frame_errors(fk, frame, contact)
            assert position <= TOLERANCE_M and angle <= TOLERANCE_RAD, (t, contact.end_effector)
        com = pin.centerOfMass(model, data, frame)
        polygon = support_polygon(PlanningContext(env, robot, 0), held)
        assert polygon_distance(polygon, com[:2]) <= 2e-3, t
    # the last frame stands on the last stance
    for contact in stances[-1]:
        assert frame_errors(fk, q[-1], contact)[0] <= TOLERANCE_M


def test_motion_generator_keeps_its_interface_contract() -> None:
    """clamber.testing.check_motion_generator on the flat plan (ok) and on the plan through a wall (failed)."""
    from clamber.interfaces import MotionGenerator as MotionGeneratorInterface
    from clamber.testing import check_motion_generator
    from clamber_kinematics.motion import MotionGenerator
    from clamber_kinematics.planfile import plan_sequence

    for document in (flat_plan(), wall_plan()):
        env = environment_from_document(document["environment"]["document"])
        generator = MotionGenerator(load_robot(), env, MotionSettings())
        assert isinstance(generator, MotionGeneratorInterface)
        check_motion_generator(generator, *plan_sequence(document, env))


def test_plan_through_a_wall_fails_with_its_transition_index() -> None:
    document = wall_plan()
    env = environment_from_document(document["environment"]["document"])
    result = add_motion(document, env, load_robot(), MotionSettings())
    motion = document["stats"]["motion"]
    assert result.status == "failed" and motion["status"] == "failed"
    assert motion["failed_transition"] == 2 and motion["reason"] == "env_collision"
    assert "transition 2" in motion["message"] and "trajectory" not in document


def test_motion_command(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    flat = write_plan(tmp_path / "flat.json", flat_plan())
    assert main(["motion", str(flat), f"out={tmp_path / 'flat_motion.json'}", "dt=0.1"]) == 0
    written = json.loads((tmp_path / "flat_motion.json").read_text())
    assert written["trajectory"]["dt"] == 0.1 and written["stats"]["motion"]["status"] == "ok"
    wall = write_plan(tmp_path / "wall.json", wall_plan())
    assert main(["motion", str(wall)]) == 1                  # written in place, with the failure
    assert json.loads(wall.read_text())["stats"]["motion"]["failed_transition"] == 2
    assert "transition 2" in capsys.readouterr().err


def test_plan_option_motion_true(tmp_path: Path) -> None:
    from clamber.app.cli import compose, run_plan

    cfg, registry = compose(["env=flat", "feasibility=[quasistatic,kinematics]", f"out={tmp_path / 'p.json'}",
                             "plot=null", "time_limit=30", "search.stop_at_first=true", "progress=false",
                             "motion=true"])
    code, document = run_plan(cfg, registry)
    assert code == 0
    motion = document["stats"]["motion"]
    assert motion["status"] in ("ok", "failed")
    if motion["status"] == "ok":
        assert document["trajectory"]["dt"] == 0.05
        assert len(document["trajectory"]["q"]) == motion["frames"]
    else:
        assert isinstance(motion["failed_transition"], int)


def test_bad_motion_input(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    def one_line_error() -> str:
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("clamber: error:"), lines
        return lines[0]

    flat = write_plan(tmp_path / "flat.json", flat_plan())
    assert main(["motion", str(tmp_path / "missing.json")]) == 2
    assert "missing.json" in one_line_error()
    assert main(["motion", str(flat), "dt=-1"]) == 2
    assert "dt" in one_line_error()
    assert main(["motion", str(flat), "colour=red"]) == 2
    one_line_error()
    other = flat_plan()
    other["robot"]["name"] = "atlas"                          # a plan for another robot
    assert main(["motion", str(write_plan(tmp_path / "atlas.json", other))]) == 2
    assert "atlas" in one_line_error()
    missing = flat_plan()
    robot_block = json.loads(json.dumps(load_robot("talos").to_document()))
    missing["config"] = {"robot": {**_robot_yaml(), "urdf": str(tmp_path / "gone.urdf")}}
    assert robot_block["name"] == "talos"
    assert main(["motion", str(write_plan(tmp_path / "gone.json", missing))]) == 2
    assert "URDF not found" in one_line_error()
    bad_frame = flat_plan()
    config_robot = _robot_yaml()
    config_robot["end_effectors"]["right_foot"]["frame"] = "not_a_frame"
    bad_frame["config"] = {"robot": config_robot}
    assert main(["motion", str(write_plan(tmp_path / "frame.json", bad_frame))]) == 2
    assert "not_a_frame" in one_line_error()
    bad_surface = flat_plan()
    bad_surface["stances"][1]["contacts"]["right_foot"]["surface"] = 7
    assert main(["motion", str(write_plan(tmp_path / "surface.json", bad_surface))]) == 2
    assert "surface" in one_line_error()


def test_unreachable_contacts_are_a_motion_failure_not_an_error(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    document = flat_plan()
    document["stances"][2]["contacts"]["left_foot"]["position"] = [1.6, 0.1, 0.0]     # 1.6 m stride
    document["stances"][3]["contacts"]["left_foot"]["position"] = [1.6, 0.1, 0.0]
    path = write_plan(tmp_path / "far.json", document)
    assert main(["motion", str(path)]) == 1
    motion = json.loads(path.read_text())["stats"]["motion"]
    assert motion["status"] == "failed" and motion["failed_transition"] == 1
    assert motion["reason"] in ("ik", "joint_limits", "balance")
    assert "Traceback" not in capsys.readouterr().err


def _robot_yaml() -> dict:  # type: ignore[type-arg]
    import yaml

    from clamber.model.robot import CONF_DIR

    return yaml.safe_load((CONF_DIR / "robot" / "talos.yaml").read_text())
