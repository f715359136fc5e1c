"""clamber_kinematics: what the checker builds once per problem and per move is reused exactly (issue 10, target 5).

The checker builds one placo solver per problem and, per parent state and moving
end effector, one :class:`~clamber_kinematics.stances.Support` (targets, polygon,
CoM height) that all the candidates of that move share; the IK then sets only what
changed since the previous solve. These tests pin that the reuse changes no bit of
any solution, and that the cheaper convergence, CoM and self-collision tests
decide as the ones they replace.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber import testing
from clamber.interfaces import PlanningContext
from clamber.model.geometry import polygon_distance
from clamber.model.types import ActionType, State
from clamber_kinematics.checker import JOINT_CONFIGURATION, Kinematics
from clamber_kinematics.collision import DOP_MARGIN, _geometry_points, bounding_dop
from clamber_kinematics.ik import IKResult
from clamber_kinematics.model import load_body
from clamber_kinematics.stances import StanceSolver, Support, heading_of


@pytest.fixture(scope="module")
def context() -> PlanningContext:
    return testing.small_context("walk_flat_with_wall")


@pytest.fixture(scope="module")
def checker(context: PlanningContext) -> Kinematics:
    return Kinematics(Kinematics.Config(), context)


def same(a: IKResult, b: IKResult) -> bool:
    return (np.array_equal(a.q, b.q) and np.array_equal(a.com, b.com) and a.converged == b.converged
            and a.iterations == b.iterations and a.position_error == b.position_error
            and a.orientation_error == b.orientation_error and a.at_limit == b.at_limit and a.failed == b.failed)


def held(ik, targets, polygon, heading, com_z) -> None:  # type: ignore[no-untyped-def]
    """The placo tasks hold exactly this problem (whatever a solve skipped setting was already there)."""
    assert set(ik._tasks) == set(targets)
    for ee, target in targets.items():
        assert np.allclose(ik._tasks[ee].T_world_frame, target, rtol=0.0, atol=1e-12), ee   # placo re-packs it
    c, s = math.cos(heading), math.sin(heading)
    assert np.array_equal(ik.pelvis.R_world_frame, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))
    assert ik.com_height.target_world[2] == com_z
    assert np.array_equal(np.asarray(ik._polygon.polygon), np.asarray(polygon)[::-1])


def test_siblings_share_one_support_per_moving_end_effector(checker, context) -> None:  # type: ignore[no-untyped-def]
    transitions = [t for t in testing.sample_transitions(context, depth=1) if t.action.type is not ActionType.BREAK]
    start = transitions[0].parent
    assert all(t.parent is start for t in transitions)
    movers = {t.action.end_effector for t in transitions}
    assert len(transitions) > 2 * len(movers)                       # several siblings per moving end effector
    verdicts = checker.reject(transitions)
    moves = checker._moves[start]
    assert set(moves) == movers
    for t, verdict in zip(transitions, verdicts):
        support = moves[t.action.end_effector].support
        assert support is not None and support.stance.contacts == t.support.contacts
        assert (verdict is None) == isinstance(t.child.get(JOINT_CONFIGURATION), np.ndarray)
    # the last solve's support tasks hold the very arrays of its Support: nothing was copied or reset
    last = transitions[-1]
    held = checker.solver.ik._task_targets
    for ee, target in moves[last.action.end_effector].support.targets.items():
        assert held[ee] is target


def test_reusing_supports_changes_no_bit_of_any_solve(context) -> None:  # type: ignore[no-untyped-def]
    """Solves sharing each move's Support arrays hold the problem's targets and equal, bit for bit,
    solves rebuilding every target and polygon."""
    body = load_body(context.robot)
    shared = StanceSolver(body, context.robot, context.environment)
    fresh = StanceSolver(body, context.robot, context.environment)
    start = State(context.environment.start)
    q0 = shared.stance_configuration(start.stance).q
    assert same(shared.stance_configuration(start.stance), fresh.stance_configuration(start.stance))
    transitions = [t for t in testing.sample_transitions(context, depth=1) if t.action.type is not ActionType.BREAK]
    # alternate the moving end effector so that the targets, polygon and heading change between solves
    by_mover: dict[str, list] = {}
    for t in transitions:
        by_mover.setdefault(t.action.end_effector, []).append(t)
    transitions = [t for row in zip(*by_mover.values()) for t in row]
    supports: dict[str, Support] = {}
    compared = 0
    for t in transitions:
        ee = t.action.end_effector
        if ee not in supports:
            supports[ee] = shared.support(t.support)
        extra = {ee: shared.target(t.contact, 0.05)}
        heading = heading_of(t.child.stance)
        a = shared.solve(q0, supports[ee], extra, heading=heading)
        held(shared.ik, {**supports[ee].targets, **extra}, supports[ee].polygon, heading, supports[ee].com_z)
        polygon = np.array(shared.polygon(t.support), copy=True)
        b = fresh.solve(q0.copy(), t.support, {ee: extra[ee].copy()}, heading=heading, polygon=polygon)
        assert same(a, b), (ee, a.iterations, b.iterations)
        compared += 1
    assert compared >= 10 and len(supports) >= 2


def test_convergence_test_decides_as_the_errors_do(checker, context) -> None:  # type: ignore[no-untyped-def]
    """Target by target with an early exit, against the largest errors of :meth:`WholeBodyIK.errors`."""
    solver = checker.solver
    ik = solver.ik
    s = ik.settings
    rng = np.random.default_rng(4)
    start = context.environment.start
    result = solver.stance_configuration(start)
    targets = solver.targets(start)
    ik._target_lists = {ee: t.tolist() for ee, t in targets.items()}
    outcomes = set()
    for k in range(300):
        q = result.q.copy()
        # offsets around the tolerances: some configurations in, some out, by one target or another
        q[:3] += rng.normal(0.0, s.position_tolerance / 3, 3)
        q[7:] += rng.normal(0.0, s.orientation_tolerance / 6, len(q) - 7) * (k % 3 == 0)
        ik.robot.state.q = q
        ik.robot.update_kinematics()
        first = list(targets)[k % len(targets)] if k % 2 else None
        pos, rot = ik.errors(targets)
        expected = pos <= s.position_tolerance and rot <= s.orientation_tolerance
        done, done_pos, done_rot = ik._converged(targets, first)
        assert done == expected, (k, pos, rot)
        if done:
            assert (done_pos, done_rot) == (pos, rot)
        outcomes.add(expected)
    assert outcomes == {True, False}


def test_com_half_plane_test_agrees_with_the_polygon_distance(checker) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(7)
    tolerance = 1e-3
    for _ in range(40):
        k = int(rng.integers(3, 9))
        angles = np.sort(rng.uniform(0.0, 2.0 * math.pi, k))
        ccw = np.c_[np.cos(angles), np.sin(angles)] * rng.uniform(0.05, 0.3) + rng.normal(0.0, 0.1, 2)
        for polygon in (ccw, ccw[::-1].copy()):                      # counter-clockwise, and the other way round
            centre = polygon.mean(axis=0)
            for point in np.vstack([centre + rng.normal(0.0, 0.15, (20, 2)),
                                    polygon + rng.normal(0.0, tolerance, polygon.shape)]):
                com = np.array([point[0], point[1], 0.9])
                expected = polygon_distance(polygon, com[:2]) <= tolerance
                assert checker.solver.com_inside(com, polygon, tolerance) == expected
    assert not checker.solver.com_inside(np.zeros(3), np.zeros((2, 2)))


def test_first_stage_of_the_self_test_answers_as_the_hulls(checker, context) -> None:  # type: ignore[no-untyped-def]
    """Tight pairs on the hulls, the others on 26-DOPs: the same answer as the hulls' broad phase."""
    from scipy.spatial import ConvexHull

    import pinocchio as pin

    scene = checker.scene
    for obj in scene.self_geometry.geometryObjects:                 # each hull DOP_MARGIN inside its DOP
        points = _geometry_points(obj.geometry)
        faces = ConvexHull(bounding_dop(points)).equations
        assert np.max(points @ faces[:, :3].T + faces[:, 3]) <= -0.5 * DOP_MARGIN, obj.name
    q0 = checker.parent_configuration(State(context.environment.start)).q
    rng = np.random.default_rng(11)
    answers = []
    for k in range(240):
        q = q0.copy()
        q[7:] += rng.normal(0.0, (0.05, 0.15, 0.4)[k % 3], len(q) - 7)
        hulls = bool(pin.computeCollisions(scene.model, scene.data, scene._self, q, True))
        assert scene.hulls_collide(q) == hulls, k
        answers.append(hulls)
    assert 0 < sum(answers) < len(answers)
