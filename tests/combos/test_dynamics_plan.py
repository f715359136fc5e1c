"""Planning with learned centroidal dynamics (Ch. VI §6.4–6.7): checker, Eq. 6.6 cost, pfs_dynamic."""
from __future__ import annotations

import json

import numpy as np
import pytest

from clamber.app.cli import compose, run_plan
from clamber.app.compose import load_env
from clamber.testing import check_edge_cost, check_feasibility_checker, small_context
from clamber.validate import validate_plan
from clamber.model.extensions import COM_STATE
from clamber_dynamics.planner import EDGE_DYNAMICS, DynamicsChecker, DynamicsCost


def _plan(tmp_path, *overrides: str):  # type: ignore[no-untyped-def]
    cfg, registry = compose([f"out={tmp_path / 'plan.json'}", "plot=null", "progress=false", *overrides])
    return run_plan(cfg, registry)


def test_checker_and_edge_cost_keep_their_contracts() -> None:
    context = small_context()
    check_feasibility_checker(DynamicsChecker, context)
    check_edge_cost(DynamicsCost, context)


def test_edge_cost_is_eq_6_6() -> None:
    from clamber.testing import sample_transitions

    context = small_context()
    transitions = sample_transitions(context)
    cost = DynamicsCost(DynamicsCost.Config(), context)
    terms = cost.terms(transitions)
    assert set(terms) == {"distance", "step", "dynamics"}
    assert np.allclose(terms["step"], 3.0)
    for t, d, dyn in zip(transitions, terms["distance"], terms["dynamics"]):
        parent = np.mean([c.position[:2] for c in t.parent.stance], axis=0)
        child = np.mean([c.position[:2] for c in t.child.stance], axis=0)
        assert np.isclose(d, np.linalg.norm(child - parent))
        assert np.isclose(dyn, 0.1 * t.child.get(EDGE_DYNAMICS).objective)


def test_dynamic_plan_on_flat_ground_validates(tmp_path) -> None:  # type: ignore[no-untyped-def]
    code, doc = _plan(tmp_path, "experiment=ch6_dynamic", "env=flat", "time_limit=30", "search.stop_at_first=true")
    assert code == 0 and doc["status"] == "success" and doc["balance"] == "dynamic"
    assert validate_plan(json.loads((tmp_path / "plan.json").read_text()), load_env("flat")).ok
    assert doc["stats"]["dynamics_optimization"][-1]["status"] in ("optimal", "iteration_limit")
    assert all("dynamics" in t["cost"]["terms"] for t in doc["transitions"])
    assert all(len(s["com"]) == 3 and len(s["com_velocity"]) == 3 for s in doc["stances"])
    assert np.allclose(doc["stances"][0]["com_velocity"], 0.0, atol=1e-6)
    assert doc["dynamics"]["stance"][-1] == len(doc["stances"]) - 1


def test_states_carry_the_predicted_com() -> None:
    from clamber.app.compose import build_planner, robot_of

    cfg, registry = compose(["experiment=ch6_dynamic", "env=flat"])
    environment = load_env("flat")
    planner = build_planner(cfg, registry, environment, robot_of(cfg))
    edges = planner.graph.expand(planner.graph.start)
    assert edges and all(e.child.get(COM_STATE) is not None for e in edges)
    grandchildren = planner.graph.expand(edges[0].child)
    assert grandchildren and all(g.child.get(COM_STATE) is not None for g in grandchildren)


def test_latest_feasible_sequence_is_kept(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """If the latest anytime solution fails the whole-sequence optimization, an earlier one is used."""
    import clamber_dynamics.planner as planner_module

    real = planner_module.sequence_problem
    calls = []

    class _Infeasible:
        def solve(self, deadline=None):  # type: ignore[no-untyped-def]
            from clamber.physics.centroidal import DynamicsResult

            return DynamicsResult("infeasible", False)

    def fake(stances, actions, *args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(len(actions))
        return _Infeasible() if len(calls) == 1 else real(stances, actions, *args, **kwargs)

    monkeypatch.setattr(planner_module, "sequence_problem", fake)
    code, doc = _plan(tmp_path, "experiment=ch6_dynamic", "env=flat", "time_limit=8", "search.epsilon=0.0")
    attempts = doc["stats"]["dynamics_optimization"]
    if len(attempts) == 1:                       # only one solution was found: nothing to fall back on
        assert code == 1 and doc["status"] == "no_plan" and "dynamically feasible" in doc["message"]
    else:
        assert code == 0 and attempts[0]["status"] == "infeasible" and doc["balance"] == "dynamic"
        assert len(doc["solutions"]) == attempts[1]["solution"] + 1
        assert validate_plan(doc, load_env("flat")).ok


def test_the_time_limit_covers_the_dynamics_optimization(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The search gets (1 − optimize_share) of the limit; every whole-sequence solve ends by the command's deadline."""
    import time

    import clamber_dynamics.planner as planner_module
    from clamber.builtin.pfs import Pfs

    searched, deadlines = [], []
    real_plan, real_problem = Pfs.plan, planner_module.sequence_problem

    def search_limits(self, limits):  # type: ignore[no-untyped-def]
        searched.append(limits)
        return real_plan(self, limits)

    def problem(*args, **kwargs):  # type: ignore[no-untyped-def]
        built = real_problem(*args, **kwargs)
        solve = built.solve
        built.solve = lambda deadline=None: deadlines.append(deadline) or solve(deadline)
        return built

    monkeypatch.setattr(Pfs, "plan", search_limits)
    monkeypatch.setattr(planner_module, "sequence_problem", problem)
    before = time.monotonic()
    code, doc = _plan(tmp_path, "experiment=ch6_dynamic", "env=flat", "time_limit=20", "search.stop_at_first=true",
                      "planner.optimize_share=0.25")
    after = time.monotonic()
    assert code == 0 and doc["balance"] == "dynamic"
    assert len(searched) == 1 and searched[0].time_limit == pytest.approx(15.0)
    assert before <= searched[0].started <= after
    assert deadlines and all(searched[0].started + 20.0 == pytest.approx(d, abs=1e-9) for d in deadlines)
    from clamber.errors import InputError

    with pytest.raises(InputError, match=r"planner.optimize_share must be in \[0, 1\), got 1.5"):
        _plan(tmp_path, "experiment=ch6_dynamic", "env=flat", "planner.optimize_share=1.5")


def test_the_gap_stride_is_dynamic_not_quasi_static() -> None:
    """§6.7.1: the 0.72 m stride over the 0.5 m gap (toe at the near edge, heel at the far one).

    The whole-body IK of the quasi-static baseline cannot hold the CoM over the standing foot while the
    swing foot reaches that far (reason ``balance``); the centroidal optimizer moves the CoM during the
    swing and finds the transition feasible, and the learned classifier agrees.
    """
    from clamber.model.types import Action, ActionType, Contact, Stance, State, Transition
    from clamber_dynamics.model import LearnedDynamics
    from clamber.physics.centroidal import OptimizerSettings, nominal_com
    from clamber_dynamics.sequence import transition_problem
    from clamber_kinematics.checker import Kinematics

    context = small_context("wide_gap")
    near, far = sorted(context.environment.surfaces, key=lambda s: s.origin[0])
    half_length = context.robot.end_effectors["left_foot"].size[0] / 2.0
    x_near = near.vertices[:, 0].max() - half_length - 0.02
    start = context.environment.start

    def placed(contact: Contact, x: float, surface: int) -> Contact:
        return Contact(contact.end_effector, np.array([x, contact.position[1], 0.0]), contact.rotation, surface)

    parent = Stance({ee: placed(start[ee], x_near, near.index) for ee in ("left_foot", "right_foot")})
    landing = placed(start["right_foot"], x_near + 0.72, far.index)
    assert landing.position[0] - half_length >= far.vertices[:, 0].min() - 1e-9
    child = parent.replace(landing)
    transition = Transition(State(parent), Action("right_foot", ActionType.MOVE), State(child, last_moved="right_foot"))

    assert Kinematics(Kinematics.Config(), context).reject([transition]) == ["balance"]
    result = transition_problem(parent, child, "right_foot", ActionType.MOVE, context.robot,
                                nominal_com(parent, context.robot), np.zeros(3), OptimizerSettings(),
                                context.environment).solve()
    assert result.feasible, result.status
    assert bool(LearnedDynamics(context.robot).predict([transition]).feasible[0])


def test_dynamic_plan_down_the_walkable_slope_validates(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """slope_25 (25°, inside the μ = 0.5 cone): a dynamics plan descends it and passes ``clamber validate``."""
    code, doc = _plan(tmp_path, "experiment=ch6_dynamic", "env=slope_25", "time_limit=60", "search.stop_at_first=true")
    assert code == 0 and doc["status"] == "success" and doc["balance"] == "dynamic", doc["message"]
    environment = load_env("slope_25")
    assert validate_plan(json.loads((tmp_path / "plan.json").read_text()), environment).ok
    slope = next(s for s in environment.surfaces if s.tilt > 0.1)
    assert sum(c["surface"] == slope.index for s in doc["stances"] for c in s["contacts"].values()) >= 4
    assert doc["stances"][-1]["contacts"]["left_foot"]["position"][2] < -1.0


@pytest.mark.slow
def test_wide_gap_dynamic_plan(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """§6.7.1: the quasi-static baseline (CWC + whole-body IK) finds no plan; the dynamics planner crosses."""
    code, doc = _plan(tmp_path, "experiment=ch6_quasistatic_wide_gap", "time_limit=20")
    assert code == 1 and doc["status"] == "no_plan"
    code, doc = _plan(tmp_path, "experiment=ch6_dynamic_wide_gap", "time_limit=30", "search.stop_at_first=true")
    assert code == 0 and doc["balance"] == "dynamic", doc["message"]
    assert validate_plan(doc, load_env("wide_gap")).ok
    xs = [max(c["position"][0] for c in s["contacts"].values()) for s in doc["stances"]]
    assert max(xs) > 1.5                          # a foot landed beyond the gap


@pytest.mark.slow
@pytest.mark.parametrize("experiment", ["ch6_quasistatic_baseline", "ch6_dynamic"])
def test_nobody_descends_the_30_degree_slope(tmp_path, experiment) -> None:  # type: ignore[no-untyped-def]
    """tan 30° > μ = 0.5: no plan; the dynamics planner's candidate sequences are certified infeasible."""
    code, doc = _plan(tmp_path, f"experiment={experiment}", "env=steep_slope", "time_limit=20")
    assert code == 1 and doc["status"] == "no_plan"
    for attempt in doc["stats"].get("dynamics_optimization", []):
        assert attempt["status"] == "infeasible"
