"""The Eq. 7.3 capturability edge cost: Eqs. 7.4–7.7 against an independent computation, and the planner."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.app.cli import compose, run_plan
from clamber.interfaces import PlanningContext
from clamber.interfaces.capturability_model import CaptureQueries
from clamber.model.robot import load_robot
from clamber.model.types import FEET, ActionType, State
from clamber.registry import build_registry
from clamber.scenes import load_scene
from clamber.testing.strategies import check_edge_cost, sample_transitions
from clamber_capturability.cost import CapturabilityCost, plan_capturability

from tests.unit.capture_models import write_sharp_models


@pytest.fixture(scope="module")
def sharp_models(tmp_path_factory):
    """Sharpened untrained networks (:func:`write_sharp_models`, seed 3)."""
    return write_sharp_models(tmp_path_factory.mktemp("capture_models"), seed=3)


def cost_on(scene: str, models: str, **options) -> CapturabilityCost:
    context = PlanningContext(load_scene(scene), load_robot("talos"), 0, strategies=build_registry())
    config = CapturabilityCost.Config(model_options={"models": models}, **options)
    return CapturabilityCost(config, context)


def forward_chain(cost: CapturabilityCost, steps: int = 3) -> list:
    """A hand-built plan: from the start, each step the candidate of the foot not moved last that goes
    0.2 m forward at 0.24 m (Fig. 3.1's model)."""
    model = cost.context.strategies.build("transition", {"name": "contact_projection", "palms": False},
                                          cost.context)
    state, chain = State(cost.context.environment.start), []
    for _ in range(steps):
        candidates = [t for t in model.candidates(state) if t.action.type is ActionType.MOVE]
        standing = {t.action.end_effector: t.parent.stance[next(f for f in FEET if f != t.action.end_effector)]
                    for t in candidates}
        t = min(candidates, key=lambda t: abs(t.child.stance[t.action.end_effector].position[0]
                                              - standing[t.action.end_effector].position[0] - 0.2) +
                abs(abs(t.child.stance[t.action.end_effector].position[1]
                        - standing[t.action.end_effector].position[1]) - 0.24))
        chain.append(t)
        state = t.child
    return chain


def independent_p_success(cost: CapturabilityCost, t, estimator: str) -> float:
    """Eq. 7.4 / 7.5 written out: states, windows, one model query at a time."""
    robot, h = cost.context.robot, np.array([0.0, 0.0, cost.context.robot.com_height])
    moving = t.action.end_effector
    standing = next(f for f in FEET if f != moving)
    parent, child = t.parent.stance, t.child.stance
    r0 = parent[standing].position + h
    l0 = robot.mass / 0.6 * (r0 - (parent.feet_midpoint + h))
    r_child = child.feet_midpoint + h
    r_sw = 0.4 * r_child + 0.6 * r0
    l_sw = robot.mass / 0.6 * (r_child - r_sw)
    if estimator == "worst_case":
        states, window = [(r0, l0)], 1 - 0.99 ** 4
    else:
        states = [(((4 - k) * r0 + (k - 1) * r_sw) / 3, ((4 - k) * l0 + (k - 1) * l_sw) / 3) for k in range(1, 5)]
        window = 0.01
    capture = cost.poses.of(parent, moving)
    pushes = [np.array([0.0, 0.6 * 93.0, 0.0]), np.array([0.0, -0.6 * 93.0, 0.0])]   # narrow_flat
    p = 1.0
    for r, l in states:
        miss = 0.0
        for delta in pushes:
            n_c = 0
            for option, contact in zip(capture.options.tolist(), capture.contacts):
                query = CaptureQueries([capture.support], np.array([option]), [contact], r[None], (l + delta)[None],
                                       np.zeros((1, 3)))
                n_c += int(cost.model.probability(query)[0] > 0.5)
            miss += window / 2 * math.exp(-0.1 * n_c)
        p *= 1.0 - miss
    return p


@pytest.mark.parametrize("estimator", ["swing", "worst_case"])
def test_plan_p_success_equals_the_independent_product(sharp_models, estimator):
    cost = cost_on("narrow_flat", sharp_models, estimator=estimator)
    chain = forward_chain(cost)
    terms = [float(cost.terms([t])["capturability"][0]) for t in chain]
    document = {"transitions": [{"cost": {"terms": {"distance": 0.2, "step": 3.0, "capturability": v}}}
                                for v in terms]}
    expected = [independent_p_success(cost, t, estimator) for t in chain]
    assert all(0.0 < p < 1.0 for p in expected)
    record = plan_capturability(document, 1000.0)
    np.testing.assert_allclose(record["c_cap"], [-math.log(p) for p in expected], rtol=1e-9)
    assert record["p_success"] == pytest.approx(float(np.prod(expected)), rel=1e-9)   # Eq. 7.6


def test_one_batched_call_prices_an_expansion_like_one_transition_at_a_time(sharp_models):
    cost = cost_on("narrow_flat", sharp_models)
    model = cost.context.strategies.build("transition", {"name": "contact_projection", "palms": False},
                                          cost.context)
    batch = model.candidates(State(cost.context.environment.start))
    together = cost.c_cap(batch)
    assert cost.calls == 1 and cost.model.calls <= 4   # one batch: at most one pass per Fig. 7.3 network
    one_by_one = np.concatenate([cost.c_cap([t]) for t in batch])
    np.testing.assert_allclose(together, one_by_one, rtol=1e-12)
    assert np.all(together > 0.0)


def test_worst_case_shares_one_value_per_parent_and_foot(sharp_models):
    cost = cost_on("narrow_flat", sharp_models, estimator="worst_case")
    model = cost.context.strategies.build("transition", {"name": "contact_projection", "palms": False},
                                          cost.context)
    batch = model.candidates(State(cost.context.environment.start))
    values = cost.p_success(batch)
    for foot in FEET:
        mine = values[[t.action.end_effector == foot for t in batch]]
        assert len(mine) > 1 and np.ptp(mine) == 0.0   # Eq. 7.5 depends on s and S_swing only
    # the released code's P(D) = 0.1 of the window, instead of the environment's 1 - 0.99^4
    scaled = cost_on("narrow_flat", sharp_models, estimator="worst_case", window_probability=0.1)
    miss, miss_scaled = 1.0 - values, 1.0 - scaled.p_success(batch)
    np.testing.assert_allclose(miss_scaled, miss * 0.1 / (1 - 0.99 ** 4), rtol=1e-9)


def test_no_disturbances_cost_nothing_and_need_no_model():
    context = PlanningContext(load_scene("flat"), load_robot("talos"), 0)   # no registry: no model is built
    check_edge_cost(CapturabilityCost, context)
    cost = CapturabilityCost(CapturabilityCost.Config(model="no_such_model"), context)
    assert context.environment.disturbances == ()
    assert np.all(cost.terms(sample_transitions(context))["capturability"] == 0.0)


def plan(tmp_path, *overrides):
    cfg, registry = compose(["env=walk_flat_with_wall", "max_expansions=60", "time_limit=300", "progress=false",
                             f"out={tmp_path / 'plan.json'}", "plot=null", *overrides])
    status, document = run_plan(cfg, registry, quiet=True)
    assert status == 0 and document["stats"]["validation"] == "passed"
    return document


def test_without_disturbances_the_plan_is_the_distance_only_plan(tmp_path):
    aware = plan(tmp_path, "experiment=ch7_capturability")
    baseline = plan(tmp_path, "experiment=ch7_capturability", "edge_cost=[distance_ch6]")
    assert aware["stats"]["capturability"]["c_cap"] == [0.0] * len(aware["transitions"])
    assert aware["stats"]["capturability"]["p_success"] == 1.0
    assert "capturability" not in baseline["stats"]
    assert aware["stances"] == baseline["stances"]
    assert [t["cost"]["total"] for t in aware["transitions"]] == [t["cost"]["total"] for t in baseline["transitions"]]


def test_the_batched_encoding_equals_the_one_query_encoding(sharp_models):
    from clamber_capturability.features import encode, encode_query, standing_foot

    cost = cost_on("rubble_with_wall", sharp_models)
    model = cost.context.strategies.build("transition", {"name": "contact_projection", "palms": False},
                                          cost.context)
    rng = np.random.default_rng(0)
    standing, options, contacts = [], [], []
    for t in model.candidates(State(cost.context.environment.start))[::7]:
        found = cost.poses.of(t.parent.stance, t.action.end_effector)
        for option, contact in zip(found.options.tolist(), found.contacts):
            standing.append(found.support)
            options.append(option)
            contacts.append(contact)
    n = len(standing)
    queries = CaptureQueries(standing, np.array(options), contacts, rng.normal(size=(n, 3)),
                             rng.normal(size=(n, 3)) * 50, np.zeros((n, 3)))
    rows = encode(queries)
    assert sum(len(ids) for ids, _ in rows.values()) == n and len(rows) >= 2
    for option, (ids, x) in rows.items():
        for i, row in zip(ids.tolist(), x):
            expected_option, expected = encode_query(standing_foot(standing[i]), contacts[i], queries.com[i],
                                                     queries.linear_momentum[i])
            assert expected_option == option
            np.testing.assert_allclose(row, expected, atol=1e-12)
