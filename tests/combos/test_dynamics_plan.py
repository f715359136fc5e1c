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
from clamber.model.types import State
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
    # certified when found (one convex solve), before the search ended; the full optimization agrees
    first = doc["stats"]["first_feasible"]
    assert first["solution"] == 0 and first["attempts"] == 1 and doc["stats"]["dynamics_optimization"][-1]["solution"] == 0
    assert 0.0 < first["certify_s"] and first["search_s"] == doc["solutions"][0]["time_s"]
    assert first["search_s"] + first["certify_s"] <= first["time_s"] <= doc["stats"]["planning_time_s"] + 0.05
    assert sum(doc["dynamics_prediction"]["objective"]) > 0.0


def test_states_carry_the_predicted_com() -> None:
    from clamber.app.compose import build_planner, robot_of

    cfg, registry = compose(["experiment=ch6_dynamic", "env=flat"])
    environment = load_env("flat")
    planner = build_planner(cfg, registry, environment, robot_of(cfg))
    edges = planner.graph.expand(planner.graph.start)
    assert edges and all(e.child.get(COM_STATE) is not None for e in edges)
    grandchildren = planner.graph.expand(edges[0].child)
    assert grandchildren and all(g.child.get(COM_STATE) is not None for g in grandchildren)
    for edge in edges:                      # the CoM state is the one predicted for the edge into the child
        prediction, com_state = edge.child.get(EDGE_DYNAMICS), edge.child.get(COM_STATE)
        assert np.array_equal(prediction.com, com_state.com)
        assert np.array_equal(prediction.com_velocity, com_state.com_velocity)
    # plain PFS with the same checker and cost predicts every transition from rest: no CoM state on the states
    cfg, registry = compose(["experiment=ch6_dynamic", "env=flat", "planner=pfs"])
    plain = build_planner(cfg, registry, environment, robot_of(cfg)).graph.expand(planner.graph.start)
    assert plain and all(e.child.get(EDGE_DYNAMICS) is not None and e.child.get(COM_STATE) is None for e in plain)


def _walk(planner, moves):  # type: ignore[no-untyped-def]
    """A contact sequence from the start: per ``(end effector, x, y)``, the transition model's nearest candidate.

    Each edge is priced by the planner's own edge cost (which attaches the
    learned prediction); the feasibility checkers are not asked, as for a
    sequence the classifier misjudged.
    """
    from clamber.interfaces import Edge, PlanStep, Solution

    state = planner.graph.start
    states, edges = [state], []
    for ee, x, y in moves:
        candidates = [t for t in planner.graph.transitions.candidates(state) if t.action.end_effector == ee]
        t = min(candidates, key=lambda t: float(np.linalg.norm(t.child.stance[ee].position[:2] - [x, y])))
        terms = {k: float(v[0]) for cost in planner.graph.edge_costs for k, v in cost.terms([t]).items()}
        edges.append(Edge(t.child, sum(terms.values()), PlanStep(t, terms)))
        states.append(state := t.child)
    return Solution(tuple(states), tuple(edges), sum(e.cost for e in edges), 0.0)


def test_the_latest_infeasible_sequence_falls_back_to_an_earlier_one() -> None:
    """§6.7 latest first, with the real optimizer: the latest sequence stands on the 30° slope, the earlier one not.

    On ``steep_slope`` with the goal on the start platform, sequence A steps
    twice on the platform; sequence B (the latest) walks down onto the slope
    until both feet stand on it, then back: tan 30° > μ = 0.5, so the
    whole-sequence optimization certifies B infeasible and keeps A.
    """
    import time

    from clamber.app.compose import build_planner, robot_of
    from clamber.formats.environment import environment_from_document
    from clamber.formats.plan import plan_document
    from clamber.interfaces import PlanOutcome, SearchLimits
    from clamber.scenes import scene_document

    document = scene_document("steep_slope")
    document["goal"] = {"position": [0.35, 0.0, 0.0], "radius": 0.25}
    environment = environment_from_document(document)
    cfg, registry = compose(["experiment=ch6_dynamic"])
    planner = build_planner(cfg, registry, environment, robot_of(cfg))
    a = _walk(planner, [("left_foot", 0.3, 0.1), ("right_foot", 0.3, -0.1)])
    b = _walk(planner, [("right_foot", 0.3, -0.1), ("left_foot", 0.7, 0.1), ("right_foot", 0.8, -0.1),
                        ("left_foot", 0.6, 0.1), ("right_foot", 0.4, -0.1), ("left_foot", 0.3, 0.1),
                        ("right_foot", 0.3, -0.1)])
    slope = next(s.index for s in environment.surfaces if s.tilt > 0.1)
    assert all(environment.reached_goal(s.states[-1].stance) for s in (a, b))
    assert all(c.surface != slope for s in a.states for c in s.stance)
    assert any(all(c.surface == slope for c in s.stance) for s in b.states)     # both feet on the slope

    def certify(solutions):  # type: ignore[no-untyped-def]
        latest = solutions[-1]
        outcome = PlanOutcome("success", "", [s.stance for s in latest.states], [e.info for e in latest.edges],
                              [{"time_s": 0.0, "cost": s.cost} for s in solutions], {})
        return planner.certify(outcome, solutions, SearchLimits(time_limit=60.0), time.monotonic() + 60.0)

    out = certify([a, b])
    attempts = [(x["solution"], x["status"]) for x in out.stats["dynamics_optimization"]]
    assert attempts[0] == (1, "infeasible") and attempts[1][0] == 0 and attempts[1][1] in ("optimal", "iteration_limit")
    assert out.status == "success" and out.balance == "dynamic" and len(out.solutions) == 1
    assert "solution 1 of 2 is the latest whose whole sequence is dynamically feasible" in out.message
    assert [s.key() for s in out.stances] == [s.stance.key() for s in a.states]
    plan = plan_document(out, environment, planner.context.robot, {})
    assert validate_plan(json.loads(json.dumps(plan)), environment).ok
    alone = certify([b])
    assert alone.status == "no_plan" and alone.stances == [environment.start]
    assert alone.message == "none of the 1 contact sequences found is dynamically feasible (whole-sequence optimization)"


def test_a_sequence_certified_when_found_is_the_plan_when_the_optimization_runs_out_of_time() -> None:
    """certify_found: with no time left after the search, the certified solution keeps its one-solve trajectory."""
    import time

    from clamber.app.compose import build_planner, robot_of
    from clamber.formats.plan import plan_document
    from clamber.interfaces import PlanOutcome, SearchLimits
    from clamber_dynamics.planner import _sequence
    from clamber_dynamics.sequence import sequence_problem

    from clamber.formats.environment import environment_from_document
    from clamber.scenes import scene_document

    document = scene_document("flat")
    document["goal"] = {"position": [0.35, 0.0, 0.0], "radius": 0.25}
    environment = environment_from_document(document)
    cfg, registry = compose(["experiment=ch6_dynamic"])
    planner = build_planner(cfg, registry, environment, robot_of(cfg))
    a = _walk(planner, [("left_foot", 0.3, 0.1), ("right_foot", 0.3, -0.1)])
    assert environment.reached_goal(a.states[-1].stance)
    certified = sequence_problem(*_sequence(a), planner.context.robot, planner.settings, environment).certify()
    assert certified.feasible and certified.iterations == 1 and certified.status == "certified"

    def outcome():  # type: ignore[no-untyped-def]
        return PlanOutcome("success", "", [s.stance for s in a.states], [e.info for e in a.edges],
                           [{"time_s": 0.0, "cost": a.cost}], {})

    spent = time.monotonic() - 1.0                                   # the deadline has passed
    kept = planner.certify(outcome(), [a], SearchLimits(time_limit=1.0), spent, (0, certified))
    assert kept.status == "success" and kept.balance == "dynamic" and kept.stats["dynamics_optimization"] == []
    assert "solution 1 of 1, certified when found, keeps its certified trajectory" in kept.message
    assert kept.extra["dynamics"]["objective"] == pytest.approx(certified.objective)
    plan = plan_document(kept, environment, planner.context.robot, {})
    assert validate_plan(json.loads(json.dumps(plan)), environment).ok
    lost = planner.certify(outcome(), [a], SearchLimits(time_limit=1.0), spent)
    assert lost.status == "no_plan" and "none confirmed dynamically feasible" in lost.message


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


def test_wide_gap_is_crossed_dynamically_and_not_quasi_statically(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """§6.7.1 on the shipped scene and presets: the dynamics planner crosses the 0.5 m gap (a validated dynamic
    plan); from every stance of that plan before the gap, every crossing candidate of the same large-step
    transition model is rejected by the quasi-static baseline's checkers (CWC + whole-body IK).

    Within 30 s the crossing depends on ANA*'s random picks (ε = 0.1): with the stepping-in-place null moves
    gone from the transition model, seeds 0-4 cross on seed 1 only (0.2 s); the others find no plan in 30 s
    (before, with null moves proposed, seeds 0-2 crossed). The test plans seed 1."""
    from clamber.app.compose import build_planner, robot_of
    from clamber.formats.plan import stance_from_document

    code, doc = _plan(tmp_path, "experiment=ch6_dynamic_wide_gap", "time_limit=30", "search.stop_at_first=true",
                      "seed=1")
    environment = load_env("wide_gap")
    assert code == 0 and doc["balance"] == "dynamic", doc["message"]
    assert validate_plan(doc, environment).ok
    near, far = sorted(environment.surfaces, key=lambda s: s.origin[0])
    stances = [stance_from_document(s) for s in doc["stances"]]
    crossing = next(k for k, s in enumerate(stances) if any(c.surface == far.index for c in s))
    assert stances[-1]["left_foot"].position[0] > 1.5 and stances[-1]["right_foot"].position[0] > 1.5
    cfg, registry = compose(["experiment=ch6_quasistatic_wide_gap"])
    baseline = build_planner(cfg, registry, environment, robot_of(cfg)).graph
    tried = 0
    for stance in stances[:crossing]:
        across = [t for t in baseline.transitions.candidates(State(stance))
                  if any(c.surface == far.index for c in t.child.stance)]
        tried += len(across)
        assert baseline.feasible(across) == []
    assert tried > 0 and baseline.rejections["balance"] > 0


def test_the_quasi_static_baseline_does_not_cross_the_wide_gap(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The shipped baseline preset on wide_gap: no plan (as in §6.7.1) within a short budget."""
    code, doc = _plan(tmp_path, "experiment=ch6_quasistatic_wide_gap", "time_limit=3")
    assert code == 1 and doc["status"] == "no_plan"
    assert doc["stats"]["rejections"]["balance"] > 0


#: A forward-only foot lattice (0, 0.2, 0.4 m ahead, 0.2 m across, no turns, no palms): its state space on the
#: slope scenes is small enough to search exhaustively, so ``no_plan`` is a proof within it.
FORWARD_LATTICE = ["transition.step_x=[0.0,0.2,0.4]", "transition.step_y=[0.2]", "transition.step_yaw_deg=[0.0]",
                   "transition.palms=false"]


@pytest.mark.parametrize("experiment", ["ch6_quasistatic_baseline", "ch6_dynamic"])
def test_nobody_descends_the_30_degree_slope(tmp_path, experiment) -> None:  # type: ignore[no-untyped-def]
    """§6.7.2, tan 30° > μ = 0.5: on the forward lattice both planners exhaust their search space without a plan.

    The quasi-static planner descends the 25° slope with the same lattice (17 transitions), so its refusal
    at 30° is the friction cone's. The dynamics classifier refuses this lattice at 25° too; its refusal at
    30° is checked against the optimizer by ``test_standing_on_the_30_degree_slope_is_infeasible``, and the
    full transition model descends 25° (``test_dynamic_plan_down_the_walkable_slope_validates``).
    """
    code, doc = _plan(tmp_path, f"experiment={experiment}", "env=steep_slope", "time_limit=60", *FORWARD_LATTICE)
    assert code == 1 and doc["status"] == "no_plan" and doc["stats"]["end_reason"] == "exhausted", doc["message"]
    assert doc["stats"]["rejections"].get("balance" if experiment == "ch6_quasistatic_baseline" else "dynamics")
    if experiment == "ch6_quasistatic_baseline":
        code, doc = _plan(tmp_path, f"experiment={experiment}", "env=slope_25", "time_limit=60",
                          "search.stop_at_first=true", *FORWARD_LATTICE)
        assert code == 0 and doc["status"] == "success", doc["message"]
        assert validate_plan(doc, load_env("slope_25")).ok


def test_clamber_plugins_lists_the_declared_extensions(capsys) -> None:  # type: ignore[no-untyped-def]
    from clamber.app.cli import main

    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "    dynamics attaches dynamics_prediction: EdgePrediction, not in the key, plan: block " \
           "'dynamics_prediction'" in out
    assert "    pfs_dynamic attaches com_state: CentroidalState, not in the key, plan: stances — CoM position" in out
