"""The centroidal momentum optimizer of Ch. VI §6.3 (clamber.physics.centroidal, clamber_dynamics.sequence)."""
from __future__ import annotations

import numpy as np
import pytest

from clamber.model.geometry import frame_from_normal_and_heading
from clamber.model.robot import load_robot
from clamber.model.types import LEFT_FOOT, RIGHT_FOOT, ActionType, Contact, Stance
from clamber.physics.centroidal import (
    GRAVITY,
    ContactSpec,
    OptimizerSettings,
    Phase,
    dynamics_document,
    nominal_com,
    optimize,
)
from clamber_dynamics.sequence import sequence_problem, transition_problem

ROBOT = load_robot("talos")
M = ROBOT.mass


def _stance(left=(0.0, 0.1, 0.0), right=(0.0, -0.1, 0.0), normal=(0.0, 0.0, 1.0)) -> Stance:
    rotation = frame_from_normal_and_heading(np.array(normal, dtype=float), 0.0)
    return Stance({LEFT_FOOT: Contact(LEFT_FOOT, np.array(left, dtype=float), rotation, 0),
                   RIGHT_FOOT: Contact(RIGHT_FOOT, np.array(right, dtype=float), rotation, 0)})


def _check_dynamics(result, tolerance: float = 1e-6) -> None:  # type: ignore[no-untyped-def]
    """Eq. 6.3 (discretised as the optimizer does), friction cones and CoPs, from the outputs alone."""
    dt = result.dt
    com, lmom, amom = result.com, result.lmom, result.amom
    total = sum(result.forces.values())
    scale = M * GRAVITY
    # l = M dr/dt (backward difference) and dl/dt = M g + Σ f (per step)
    assert np.max(np.abs(M * np.diff(com, axis=0) / dt - lmom[1:])) < tolerance * scale
    assert np.max(np.abs(np.diff(lmom, axis=0) / dt - (np.array([0, 0, -M * GRAVITY]) + total))) < tolerance * scale
    # dk/dt = Σ (cop − r_mid) × f + τ (forces are zero off contact)
    r_mid = 0.5 * (com[:-1] + com[1:])
    rate = sum(np.cross(result.cops[ee] - r_mid, f) + result.torques[ee] for ee, f in result.forces.items())
    assert np.max(np.abs(np.diff(amom, axis=0) / dt - rate)) < 1e-6 * scale


def test_standing_still_has_zero_momenta_and_splits_the_weight() -> None:
    stance = _stance()
    problem = sequence_problem([stance], [], ROBOT, OptimizerSettings())
    result = problem.solve()
    assert result.feasible and result.status == "optimal"
    assert np.max(np.abs(result.lmom)) < 1e-5 and np.max(np.abs(result.amom)) < 1e-5
    for ee in (LEFT_FOOT, RIGHT_FOOT):
        assert np.allclose(result.forces[ee], [0.0, 0.0, M * GRAVITY / 2], atol=1e-3)
        assert np.allclose(result.cops[ee][:, :2], stance[ee].position[:2], atol=1e-5)
    assert np.allclose(result.com, nominal_com(stance, ROBOT), atol=1e-6)
    _check_dynamics(result)


def test_a_step_obeys_eq_6_3_friction_and_cop_limits() -> None:
    parent = _stance()
    child = parent.replace(Contact(LEFT_FOOT, np.array([0.3, 0.1, 0.0]), parent[LEFT_FOOT].rotation, 0))
    result = transition_problem(parent, child, LEFT_FOOT, ActionType.MOVE, ROBOT, None, None,
                                OptimizerSettings()).solve()
    assert result.feasible and result.objective > 0.0
    assert set(result.terms) == {"lmom", "lmom_rate", "amom", "amom_rate", "force", "torque", "lateral", "cop"}
    assert np.isclose(sum(result.terms.values()), result.objective)
    _check_dynamics(result)
    for t, names in enumerate(result.in_contact):
        for ee, series in result.forces.items():
            f = series[t]
            if ee not in names:
                assert np.allclose(f, 0.0)
                continue
            assert np.hypot(f[0], f[1]) <= 0.5 * f[2] + 1e-6            # flat ground: normal = z
            local = result.cops[ee][t] - (parent[ee].position if t < 5 else child[ee].position)
            assert abs(local[0]) <= 0.1 + 1e-6 and abs(local[1]) <= 0.06 + 1e-6
    assert result.in_contact[0] == [LEFT_FOOT, RIGHT_FOOT] and result.in_contact[-1] == [RIGHT_FOOT]
    box = np.asarray(OptimizerSettings().final_box)
    assert np.all(np.abs(result.final_com - nominal_com(child, ROBOT)) <= box + 1e-6)


def test_tilted_contacts_respect_their_own_cones() -> None:
    normal = np.array([np.sin(0.3), 0.0, np.cos(0.3)])
    stance = _stance(normal=normal)
    result = sequence_problem([stance], [], ROBOT, OptimizerSettings()).solve()
    assert result.feasible
    for ee in (LEFT_FOOT, RIGHT_FOOT):
        f = result.forces[ee]
        fn = f @ normal
        ft = np.linalg.norm(f - fn[:, None] * normal, axis=1)
        assert np.all(ft <= 0.5 * fn + 1e-6)


def test_standing_on_the_30_degree_slope_is_infeasible() -> None:
    """tan 30° = 0.577 > μ = 0.5: the summed contact force cannot hold the weight (steep_slope, §6.7.2)."""
    normal = np.array([np.sin(np.radians(30.0)), 0.0, np.cos(np.radians(30.0))])
    result = sequence_problem([_stance(normal=normal)], [], ROBOT, OptimizerSettings()).solve()
    assert not result.feasible and result.status == "infeasible"
    assert result.com is None and result.objective == float("inf")
    gentle = np.array([np.sin(np.radians(25.0)), 0.0, np.cos(np.radians(25.0))])     # tan 25° = 0.466 < μ
    assert sequence_problem([_stance(normal=gentle)], [], ROBOT, OptimizerSettings()).solve().feasible


def test_a_deadline_bounds_the_solve_and_never_claims_infeasibility() -> None:
    import time

    parent = _stance()
    child = parent.replace(Contact(LEFT_FOOT, np.array([0.3, 0.1, 0.0]), parent[LEFT_FOOT].rotation, 0))

    def problem():  # type: ignore[no-untyped-def]
        return transition_problem(parent, child, LEFT_FOOT, ActionType.MOVE, ROBOT, None, None, OptimizerSettings())

    past = problem().solve(deadline=time.monotonic() - 1.0)
    assert past.status == "time_limit" and not past.feasible and past.com is None
    free = problem().solve()
    later = problem().solve(deadline=time.monotonic() + 600.0)
    assert free.feasible and later.feasible and later.objective == pytest.approx(free.objective, rel=1e-9)


def test_a_foot_three_metres_away_in_one_second_is_infeasible() -> None:
    parent = _stance()
    child = parent.replace(Contact(LEFT_FOOT, np.array([3.0, 0.1, 0.0]), parent[LEFT_FOOT].rotation, 0))
    result = transition_problem(parent, child, LEFT_FOOT, ActionType.MOVE, ROBOT, None, None,
                                OptimizerSettings()).solve()
    assert result.status == "infeasible" and not result.feasible
    whole = sequence_problem([parent, child], [(LEFT_FOOT, ActionType.MOVE)], ROBOT, OptimizerSettings()).solve()
    assert whole.status == "infeasible"


def test_whole_sequence_stops_and_labels_every_step() -> None:
    s0 = _stance()
    s1 = s0.replace(Contact(LEFT_FOOT, np.array([0.25, 0.1, 0.0]), s0[LEFT_FOOT].rotation, 0))
    s2 = s1.replace(Contact(RIGHT_FOOT, np.array([0.5, -0.1, 0.0]), s0[RIGHT_FOOT].rotation, 0))
    result = sequence_problem([s0, s1, s2], [(LEFT_FOOT, ActionType.MOVE), (RIGHT_FOOT, ActionType.MOVE)], ROBOT,
                              OptimizerSettings()).solve()
    assert result.feasible
    assert np.allclose(result.lmom[-1], 0.0, atol=1e-5)
    assert result.labels == [0] * 10 + [1] * 10 + [2] * 5
    assert len(result.com) == len(result.labels) + 1
    _check_dynamics(result)
    block = dynamics_document(result)
    assert block["stance"][0] == 0 and block["stance"][-1] == 2 and len(block["forces"][LEFT_FOOT]) == 25


def test_dynamics_block_passes_clamber_validate() -> None:
    from clamber.formats.plan import plan_document
    from clamber.interfaces import PlanOutcome, PlanStep
    from clamber.model.types import Action, State, Transition
    from clamber.scenes import load_scene
    from clamber.validate import validate_plan

    environment = load_scene("flat")
    s0 = environment.start
    foot = s0[LEFT_FOOT]
    s1 = s0.replace(Contact(LEFT_FOOT, foot.position + np.array([0.3, 0.0, 0.0]), foot.rotation, foot.surface))
    result = sequence_problem([s0, s1], [(LEFT_FOOT, ActionType.MOVE)], ROBOT, OptimizerSettings(),
                              environment).solve()
    assert result.feasible

    step = PlanStep(Transition(State(s0), Action(LEFT_FOOT, ActionType.MOVE), State(s1, LEFT_FOOT)), {"step": 1.0})
    outcome = PlanOutcome("no_plan", "", [s0, s1], [step], [], {}, balance="dynamic",
                          extra={"dynamics": dynamics_document(result)})
    document = plan_document(outcome, environment, ROBOT, {})
    report = validate_plan(document, environment, ROBOT)
    assert report.ok, report.summary()
    # and a broken block is caught: forces halved break dl/dt = M g + Σ f
    document["dynamics"]["forces"][LEFT_FOOT] = [[v / 2 for v in row] for row in
                                                document["dynamics"]["forces"][LEFT_FOOT]]
    assert not validate_plan(document, environment, ROBOT).ok


def test_phases_api_and_settings() -> None:
    spec = ContactSpec("left_foot", np.array([0.0, 0.1, 0.0]), np.eye(3), (0.2, 0.12))
    other = ContactSpec("right_foot", np.array([0.0, -0.1, 0.0]), np.eye(3), (0.2, 0.12))
    com = np.array([0.0, 0.0, 0.877])
    result = optimize([Phase((spec, other), 3, 7)], M, com, np.zeros(3), com, stop_at_end=True)
    assert result.feasible and result.labels == [7, 7, 7]
    with pytest.raises(ValueError):
        optimize([], M, com, np.zeros(3), com)


def test_scp_iterations_reuse_their_clarabel_solver_with_the_same_result(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """One solver per sparsity pattern (with / without trust region), updated in place: the same SCP as new ones."""
    import clarabel

    import clamber.physics.centroidal as centroidal

    parent = _stance()
    child = parent.replace(Contact(LEFT_FOOT, np.array([0.3, 0.1, 0.0]), parent[LEFT_FOOT].rotation, 0))

    def problem():  # type: ignore[no-untyped-def]
        return transition_problem(parent, child, LEFT_FOOT, ActionType.MOVE, ROBOT, None, None, OptimizerSettings())

    built = []
    real = clarabel.DefaultSolver
    monkeypatch.setattr(centroidal.clarabel, "DefaultSolver", lambda *args: built.append(1) or real(*args))
    reused = problem().solve()
    assert reused.iterations >= 3 and 1 <= len(built) <= 2
    fresh_problem = problem()
    fresh_problem._solvers = type("Forgetful", (dict,), {"__setitem__": lambda self, key, value: None})()
    built.clear()
    fresh = fresh_problem.solve()
    assert len(built) == fresh.iterations == reused.iterations and reused.status == fresh.status == "optimal"
    assert reused.objective == pytest.approx(fresh.objective, rel=1e-6)
    np.testing.assert_allclose(reused.com, fresh.com, atol=1e-5)


def test_certify_decides_feasibility_as_the_full_solve_does() -> None:
    """One convex solve without the k rows: the verdicts of ``solve`` (slopes, a 3 m step), a feasible trajectory."""
    import time

    def normal(degrees: float) -> np.ndarray:
        return np.array([np.sin(np.radians(degrees)), 0.0, np.cos(np.radians(degrees))])

    parent = _stance()
    far = parent.replace(Contact(LEFT_FOOT, np.array([3.0, 0.1, 0.0]), parent[LEFT_FOOT].rotation, 0))
    near = parent.replace(Contact(LEFT_FOOT, np.array([0.3, 0.1, 0.0]), parent[LEFT_FOOT].rotation, 0))
    cases = [([_stance(normal=normal(30.0))], [], False), ([_stance(normal=normal(25.0))], [], True),
             ([parent, far], [(LEFT_FOOT, ActionType.MOVE)], False),
             ([parent, near, parent], [(LEFT_FOOT, ActionType.MOVE), (LEFT_FOOT, ActionType.MOVE)], True)]
    for stances, actions, feasible in cases:
        certified = sequence_problem(stances, actions, ROBOT, OptimizerSettings()).certify()
        solved = sequence_problem(stances, actions, ROBOT, OptimizerSettings()).solve()
        assert certified.feasible == solved.feasible == feasible
        assert certified.status == ("certified" if feasible else "infeasible") and certified.iterations == 1
        if feasible:
            _check_dynamics(certified)                       # Eq. 6.3 with k integrated exactly
            assert certified.objective >= solved.objective   # not optimized
            assert np.allclose(certified.lmom[-1], 0.0, atol=1e-5)
    stances, actions = cases[-1][:2]
    past = sequence_problem(stances, actions, ROBOT, OptimizerSettings()).certify(deadline=time.monotonic() - 1.0)
    assert past.status == "time_limit" and not past.feasible


def test_a_first_solve_stopped_by_the_solver_is_a_solver_error_not_infeasible(monkeypatch) -> None:
    """A first convex solve that ends without a point for a reason other than infeasibility or the deadline
    (here clarabel's iteration cap of 1) is ``solver_error`` in both ``solve`` and ``certify``: never a claim
    of infeasibility."""
    from clamber.physics import centroidal

    capped = centroidal._clarabel_settings()
    capped.max_iter = 1
    monkeypatch.setattr(centroidal, "_SETTINGS", capped)
    parent = _stance()
    child = parent.replace(Contact(LEFT_FOOT, np.array([0.3, 0.1, 0.0]), parent[LEFT_FOOT].rotation, 0))
    for run in ("solve", "certify"):
        problem = transition_problem(parent, child, LEFT_FOOT, ActionType.MOVE, ROBOT, None, None, OptimizerSettings())
        result = getattr(problem, run)()
        assert result.status == "solver_error" and not result.feasible and result.iterations == 1, run
