"""The vectorised capturability cost (Eqs. 7.4–7.7) equals the per-query computation it replaced.

The reference below is the cost as it was computed before the expansion-wide
arrays: each transition's checked states (Eq. 7.4 or 7.5) one by one, the
disturbances D(r) at each, and one model query per (state, δ_i, capture
option) through the ``CapturabilityModel`` interface.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from clamber.hookspecs import hookimpl
from clamber.interfaces import PlanningContext, StrategyConfig
from clamber.interfaces.capturability_model import CapturabilityModel, CaptureOption, CaptureQueries
from clamber.model.robot import load_robot
from clamber.model.types import FEET, ActionType, State
from clamber.registry import Registry, build_registry
from clamber.scenes import load_scene
from clamber_capturability.cost import CapturabilityCost
from clamber_capturability.estimators import SWING, step_cycle
from clamber_capturability.features import OptionTable, encode, encode_states
from clamber_capturability.model import LearnedCapturability

from tests.unit.capture_models import write_sharp_models


@pytest.fixture(scope="module")
def sharp_models(tmp_path_factory):
    """Sharpened untrained networks (:func:`write_sharp_models`, seed 11)."""
    return write_sharp_models(tmp_path_factory.mktemp("capture_models_batched"), seed=11)


class PerQuery(CapturabilityModel):
    """A model known only through the interface: the learned networks behind ``probability``."""

    @dataclass
    class Config(StrategyConfig):
        name: str = "per_query"
        models: str = ""

    def __init__(self, config, context) -> None:
        super().__init__(config, context)
        self.learned = LearnedCapturability(LearnedCapturability.Config(models=config.models), context)

    def probability(self, queries: CaptureQueries) -> np.ndarray:
        return self.learned.probability(queries)


class PerQueryPlugin:
    @hookimpl
    def clamber_capturability_models(self):  # type: ignore[no-untyped-def]
        return {"per_query": PerQuery}


@pytest.fixture(scope="module")
def registry() -> Registry:
    manager = build_registry().manager
    manager.register(PerQueryPlugin(), name="test_per_query")
    return Registry(manager)


def cost_on(registry, scene: str, models: str, model: str = "learned", **options) -> CapturabilityCost:
    context = PlanningContext(load_scene(scene), load_robot("talos"), 0, strategies=registry)
    return CapturabilityCost(CapturabilityCost.Config(model=model, model_options={"models": models}, **options),
                             context)


def random_transitions(cost: CapturabilityCost, seed: int, count: int) -> list:
    """``count`` foot transitions drawn at random from a random walk of foot steps from the start: several
    parents, both feet, one batch."""
    model = cost.context.strategies.build("transition", {"name": "contact_projection", "palms": False},
                                          cost.context)
    rng = np.random.default_rng(seed)
    state, pool = State(cost.context.environment.start), []
    for _ in range(4):
        level = [t for t in model.candidates(state) if t.action.type is ActionType.MOVE]
        pool.extend(level)
        state = level[int(rng.integers(len(level)))].child
    return [pool[i] for i in rng.choice(len(pool), size=min(count, len(pool)), replace=False)]


def reference_p_success(cost: CapturabilityCost, transitions) -> np.ndarray:
    """P_success(ε) of each transition, one transition, state, disturbance and capture option at a time."""
    config, robot = cost.config, cost.context.robot
    out = np.ones(len(transitions))
    for k, t in enumerate(transitions):
        if t.action.type is not ActionType.MOVE or t.action.end_effector not in FEET:
            continue
        capture = cost.poses.of(t.parent.stance, t.action.end_effector)
        cycle = step_cycle(t.parent.stance, t.support, t.child.stance, robot)
        if config.estimator == "worst_case":
            states = [(cycle.com_start, cycle.momentum_start, SWING)]
        else:
            coms, momenta = cycle.swing_states(config.swing_samples)
            states = [(c, m, SWING / config.swing_samples) for c, m in zip(coms, momenta)]
        for com, momentum, duration in states:
            found = cost.field.at(com)
            if found is None:
                continue
            window = found.over(duration)
            if config.window_probability is not None:
                window = window * (config.window_probability / max(float(window.sum()), 1e-300))
            miss = 0.0
            for delta, p in zip(found.samples, window):
                n_c = 0
                for option, contact in zip(capture.options.tolist(), capture.contacts):
                    query = CaptureQueries([capture.support], np.array([option]), [contact], com[None],
                                           (momentum + delta)[None], np.zeros((1, 3)))
                    n_c += int(cost.model.probability(query)[0] > config.threshold)
                miss += p * math.exp(-config.gamma * n_c)
            out[k] *= 1.0 - miss
    return np.clip(out, 0.0, 1.0)


@pytest.mark.parametrize("scene, seed, options", [
    ("rubble_with_wall", 2, {"estimator": "swing"}),   # all four options (palms of both sides)
    ("rubble_with_wall", 1, {"estimator": "worst_case"}),
    ("narrow_flat", 2, {"estimator": "swing", "swing_samples": 3, "window_probability": 0.026}),
])
def test_one_batched_call_equals_the_per_query_computation(registry, sharp_models, scene, seed, options):
    cost = cost_on(registry, scene, sharp_models, **options)
    batch = random_transitions(cost, seed, 14)
    fast = cost.p_success(batch)
    assert cost.calls == 1 and cost.model.calls <= 4   # one batched call, one pass per Fig. 7.3 network
    expected = reference_p_success(cost, batch)
    assert np.count_nonzero(expected < 1.0) >= len(batch) // 2 and np.all(expected > 0.0)
    np.testing.assert_allclose(fast, expected, rtol=1e-6, atol=0.0)
    with np.errstate(divide="ignore"):
        np.testing.assert_allclose(cost.c_cap(batch), np.minimum(-np.log(expected), 100.0), rtol=1e-6, atol=1e-12)


def test_a_model_known_only_by_its_interface_prices_the_same(registry, sharp_models):
    learned = cost_on(registry, "rubble_with_wall", sharp_models)
    generic = cost_on(registry, "rubble_with_wall", sharp_models, model="per_query")
    batch = random_transitions(learned, 2, 20)
    expected = learned.p_success(batch)
    np.testing.assert_allclose(generic.p_success(batch), expected, rtol=1e-6)
    assert generic.calls == 1 and generic.queries == learned.queries > 20 * 4


def test_states_encoded_from_a_table_equal_the_query_encoding(registry, sharp_models):
    cost = cost_on(registry, "rubble_with_wall", sharp_models)
    sets = {id(c): c for c in (cost.poses.of(t.parent.stance, t.action.end_effector)
                               for t in random_transitions(cost, 6, 14))}.values()
    sets = list(sets)
    assert {int(o) for c in sets for o in c.options} == {int(o) for o in CaptureOption}   # palms of both sides
    table = OptionTable.concatenate([c.table for c in sets])
    owner = np.repeat(np.arange(len(sets)), [len(c.options) for c in sets])
    contacts = [c for s in sets for c in s.contacts]
    rng = np.random.default_rng(5)
    rows = rng.integers(len(table), size=300)
    com, momentum = rng.normal(size=(300, 3)), rng.normal(size=(300, 3)) * 60.0
    queries = CaptureQueries([sets[i].support for i in owner[rows]], table.option[rows],
                             [contacts[i] for i in rows], com, momentum, np.zeros((300, 3)))
    expected, got = encode(queries), encode_states(table, rows, com, momentum)
    assert set(got) == set(expected)
    for option, (ids, x) in expected.items():
        np.testing.assert_array_equal(got[option][0], ids)
        np.testing.assert_allclose(got[option][1], x, rtol=0.0, atol=1e-12)
