"""The inference path of clamber_dynamics (§6.5–6.6): batched encoding and the fused float32 networks.

``LearnedDynamics.predict`` encodes a batch in a few array operations
(``encode_batch``) and runs each category's two networks as one fused pass
(``FusedNetworks``); both must give what the per-transition encoding
(``encode``) and the torch modules (``CategoryModel.predict``, as training
evaluates them) give, on the shipped models and on real transitions. No
timing here (see ``benchmarks/bench_dynamics.py``).
"""
from __future__ import annotations

import numpy as np
import pytest

from clamber.builtin.transition import ContactProjection
from clamber.model.geometry import frame_from_normal_and_heading, frame_from_normal_up
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.scenes import load_scene
from clamber.testing import sample_transitions, small_context
from clamber.model.types import (FEET, HANDS, LEFT_FOOT, LEFT_HAND, RIGHT_FOOT, RIGHT_HAND, Action, ActionType, Contact,
                           Stance, State, Transition)
from clamber_dynamics.categories import CATEGORIES, DIMENSIONS, decode_outputs, encode, encode_batch
from clamber_dynamics.model import LearnedDynamics, default_models
from clamber.model.extensions import COM_STATE, CentroidalState
from clamber.physics.centroidal import nominal_com

ROBOT = load_robot("talos")
SHIPPED = default_models("talos")


# --- transitions ------------------------------------------------------------------------------------

def _contact(ee: str, position, rotation) -> Contact:  # type: ignore[no-untyped-def]
    return Contact(ee, np.array(position, dtype=float), rotation, 0)


def _foot(ee: str, x: float, y: float, heading: float, z: float = 0.0) -> Contact:
    return _contact(ee, [x, y, z], frame_from_normal_and_heading(np.array([0.0, 0.0, 1.0]), heading))


def _palm(ee: str, side: float, x: float = 0.3, z: float = 1.1) -> Contact:
    return _contact(ee, [x, 0.6 * side, z], frame_from_normal_up(np.array([0.1, -side, 0.05])))


def _every_move(state: State) -> list[Transition]:
    """Every move, add and break out of ``state`` (both sides): each Fig. 6.4 category it allows."""
    stance = state.stance
    out = []
    for ee in FEET:
        side = 1.0 if ee == LEFT_FOOT else -1.0
        for k, step in enumerate((0.25, 0.4)):
            child = stance.replace(_foot(ee, stance[ee].position[0] + step, 0.12 * side, 0.2 + 0.1 * k, 0.03 * k))
            out.append(Transition(state, Action(ee, ActionType.MOVE), State(child, ee)))
    for ee in HANDS:
        side = 1.0 if ee == LEFT_HAND else -1.0
        if ee in stance:
            out.append(Transition(state, Action(ee, ActionType.BREAK), State(stance.without(ee), ee)))
            moved = stance.replace(_palm(ee, side, 0.55, 1.2))
            out.append(Transition(state, Action(ee, ActionType.MOVE), State(moved, ee)))
        else:
            out.append(Transition(state, Action(ee, ActionType.ADD), State(stance.replace(_palm(ee, side)), ee)))
    return out


def _synthetic() -> list[list[Transition]]:
    feet = Stance({LEFT_FOOT: _foot(LEFT_FOOT, 0.0, 0.1, 0.3), RIGHT_FOOT: _foot(RIGHT_FOOT, 0.1, -0.1, 0.25)})
    left = feet.replace(_palm(LEFT_HAND, 1.0))
    right = feet.replace(_palm(RIGHT_HAND, -1.0))
    both = left.replace(_palm(RIGHT_HAND, -1.0))
    states = [State(feet), State(left, values={COM_STATE: CentroidalState([0.1, 0.05, 0.85], [0.2, -0.1, 0.05])}),
              State(right, values={COM_STATE: CentroidalState([0.0, -0.05, 0.9], [0.1, 0.3, 0.0])}), State(both)]
    return [_every_move(state) for state in states]


def _expansions(count: int = 40, seed: int = 0) -> list[list[Transition]]:
    """The successors of real planner expansions on ``rubble_corridor``; some parents carry a CoM state."""
    context = PlanningContext(load_scene("rubble_corridor", seed), ROBOT, seed)
    model = ContactProjection(ContactProjection.Config(), context)
    rng = np.random.default_rng(seed)
    batches: list[list[Transition]] = []
    state = State(context.environment.start)
    while len(batches) < count:
        if len(batches) % 2:
            com = nominal_com(state.stance, ROBOT) + rng.normal(0.0, 0.05, 3)
            state = state.with_value(COM_STATE, CentroidalState(com, rng.normal(0.0, 0.2, 3)))
        candidates = model.candidates(state)
        if not candidates:
            state = State(context.environment.start)
            continue
        batches.append(candidates)
        state = candidates[int(rng.integers(len(candidates)))].child
    return batches


@pytest.fixture(scope="module")
def batches() -> list[list[Transition]]:
    return _synthetic() + _expansions()


@pytest.fixture(scope="module")
def dynamics() -> LearnedDynamics:
    return LearnedDynamics(ROBOT)


def _parent_com(state: State) -> tuple[np.ndarray, np.ndarray]:
    com_state = state.get(COM_STATE)
    if com_state is None:
        return nominal_com(state.stance, ROBOT), np.zeros(3)
    return com_state.com, com_state.com_velocity


def _reference(dynamics: LearnedDynamics, transitions: list[Transition]) -> dict[str, np.ndarray]:
    """Per transition: ``encode``, the torch modules of its category, ``decode_outputs``."""
    rows: dict[str, list] = {k: [] for k in ("categories", "probability", "objective", "com", "com_velocity")}
    for t in transitions:
        r0, v0 = _parent_com(t.parent)
        category, x, frame = encode(t.parent.stance, t.child.stance, t.action.end_effector, t.action.type, r0, v0)
        p, y = dynamics.models[category].predict(x[None, :])
        cost, com, velocity = decode_outputs(frame, y[0])
        for key, value in zip(rows, (category, p[0], max(cost, 0.0), com, velocity)):
            rows[key].append(value)
    return {k: np.array(v) for k, v in rows.items()}


def _close(got: np.ndarray, expected: np.ndarray, rtol: float = 1e-5) -> bool:
    """Equal to float32 rounding: relative to each value and to the column's scale in the batch.

    The networks' outputs are sums of many float32 terms; where the inputs lie
    far outside the training data (a feature whose training spread was nil has
    a standard deviation of 1e-6) those terms are large and cancel, so a value
    near 0 can differ by float32 rounding of the batch's largest values.
    """
    expected = np.asarray(expected, dtype=float)
    scale = np.max(np.abs(expected), axis=0, keepdims=True) if expected.size else 0.0
    return bool(np.all(np.abs(got - expected) <= rtol * (np.abs(expected) + scale) + 1e-9))


# --- encoding ---------------------------------------------------------------------------------------

def test_synthetic_batches_cover_every_category_on_both_sides(batches) -> None:  # type: ignore[no-untyped-def]
    from clamber_dynamics.categories import category_of, is_mirrored

    seen = {(category_of(t.parent.stance, t.action.end_effector, t.action.type), is_mirrored(t.action.end_effector))
            for batch in _synthetic() for t in batch}
    assert seen == {(c, side) for c in CATEGORIES for side in (False, True)}


def test_batch_encoding_is_encode_row_by_row(batches) -> None:  # type: ignore[no-untyped-def]
    for batch in batches:
        parent = batch[0].parent
        r0, v0 = _parent_com(parent)
        moves = [(t.action.end_effector, t.action.type) for t in batch]
        new = [t.contact for t in batch if t.action.type is not ActionType.BREAK]
        encoded = encode_batch(parent.stance, moves, [c.position for c in new], [c.rotation for c in new], r0, v0)
        assert encoded.present == tuple(sorted(set(encoded.categories.tolist())))
        for i, t in enumerate(batch):
            category, x, frame = encode(parent.stance, t.child.stance, t.action.end_effector, t.action.type, r0, v0)
            assert encoded.categories[i] == category and encoded.mirrored[i] == frame.mirrored
            np.testing.assert_allclose(encoded.inputs[i, :len(x)], x, rtol=0.0, atol=1e-12)
            assert not np.any(encoded.inputs[i, len(x):])
            local = np.array([[0.1, -0.2, 0.9], [0.3, 0.1, -0.05]])
            rows = np.zeros((len(batch), 6))
            rows[i] = local.ravel()
            com, velocity = encoded.com_out(rows)
            np.testing.assert_allclose(com[i], frame.point_out(local[0]), rtol=0.0, atol=1e-12)
            np.testing.assert_allclose(velocity[i], frame.vector_out(local[1]), rtol=0.0, atol=1e-12)


# --- networks ---------------------------------------------------------------------------------------

def test_fused_networks_match_the_torch_modules_on_the_shipped_test_set(dynamics) -> None:  # type: ignore[no-untyped-def]
    with np.load(SHIPPED / "testset.npz") as stored:
        xs = {c: stored[f"x_{c}"] for c in CATEGORIES}
    inputs = np.zeros((sum(len(x) for x in xs.values()), max(DIMENSIONS.values())))
    categories = np.concatenate([np.full(len(x), c) for c, x in xs.items()])
    k = 0
    for x in xs.values():
        inputs[k:k + len(x), :x.shape[1]] = x
        k += len(x)
    order = np.random.default_rng(0).permutation(len(inputs))      # categories interleaved, as in a batch
    inputs, categories = inputs[order], categories[order]
    probability, outputs = dynamics.networks.predict(inputs, categories)
    assert probability.shape == (len(inputs),) and outputs.shape == (len(inputs), 7)
    for c in CATEGORIES:
        rows = categories == c
        p, y = dynamics.models[c].predict(inputs[rows, :DIMENSIONS[c]])
        np.testing.assert_allclose(probability[rows], p, rtol=0.0, atol=1e-6)
        assert _close(outputs[rows], y), c
        assert np.all(outputs[rows, 0] >= 0.0)
    empty_p, empty_y = dynamics.networks.predict(np.zeros((0, 36)), np.zeros(0, dtype=np.int64))
    assert empty_p.shape == (0,) and empty_y.shape == (0, 7)


def test_predict_matches_the_torch_modules_on_real_transitions(batches, dynamics) -> None:  # type: ignore[no-untyped-def]
    categories = set()
    for batch in batches:
        got = dynamics.predict(batch)
        expected = _reference(dynamics, batch)
        assert np.array_equal(got.categories, expected["categories"])
        categories |= set(got.categories.tolist())
        np.testing.assert_allclose(got.probability, expected["probability"], rtol=0.0, atol=1e-5)
        assert _close(got.objective, expected["objective"]) and np.all(got.objective >= 0.0)
        assert _close(got.com, expected["com"]) and _close(got.com_velocity, expected["com_velocity"])
        borderline = np.abs(expected["probability"] - dynamics.threshold) < 1e-5
        assert np.array_equal(got.feasible[~borderline], expected["probability"][~borderline] >= dynamics.threshold)
    assert categories == set(CATEGORIES)


def test_a_batch_of_several_parents_is_encoded_per_parent(dynamics) -> None:  # type: ignore[no-untyped-def]
    transitions = sample_transitions(small_context("walk_flat_with_wall"), depth=3)
    parents = {id(t.parent) for t in transitions}
    assert len(parents) > 1
    mixed = transitions[1::2] + transitions[::2]                    # parents interleaved
    calls = dynamics.calls
    together = dynamics.predict(mixed)
    assert dynamics.calls - calls == len(set(together.categories.tolist()))   # one call per category
    expected = _reference(dynamics, mixed)
    assert np.array_equal(together.categories, expected["categories"])
    np.testing.assert_allclose(together.probability, expected["probability"], rtol=0.0, atol=1e-5)
    for key in ("objective", "com", "com_velocity"):
        assert _close(getattr(together, key), expected[key]), key
    for parent in parents:
        rows = [i for i, t in enumerate(mixed) if id(t.parent) == parent]
        alone = dynamics.predict([mixed[i] for i in rows])
        assert np.array_equal(together.categories[rows], alone.categories)
        np.testing.assert_allclose(together.probability[rows], alone.probability, rtol=0.0, atol=1e-5)
        assert _close(together.com[rows], alone.com) and _close(together.com_velocity[rows], alone.com_velocity)
    empty = dynamics.predict([])
    assert empty.feasible.shape == (0,) and empty.com.shape == (0, 3) and dynamics.calls - calls > 0


class _AtRest(LearnedDynamics):
    """A model that forgets every parent's CoM state (always starts at rest): breaks the DynamicsModel contract."""

    def predict(self, transitions):  # type: ignore[no-untyped-def]
        bare = {id(t.parent): State(t.parent.stance, t.parent.last_moved) for t in transitions}
        return super().predict([Transition(bare[id(t.parent)], t.action, t.child) for t in transitions])


def test_learned_dynamics_keeps_the_dynamics_model_contract() -> None:
    """clamber.testing.check_dynamics_model on the shipped models; a model ignoring COM_STATE fails it."""
    from clamber.interfaces import DynamicsModel
    from clamber.testing import check_dynamics_model

    context = small_context("walk_flat_with_wall")
    assert isinstance(LearnedDynamics(ROBOT), DynamicsModel)
    check_dynamics_model(LearnedDynamics(ROBOT), context)
    with pytest.raises(AssertionError, match="the parent's COM_STATE must enter the prediction"):
        check_dynamics_model(_AtRest(ROBOT), context)


def test_loading_gives_the_stored_weights_exactly_and_the_fused_layout_copies_them() -> None:
    """The float16 weights of a model file, as float32, in the modules (on the CPU) and in the fused layers."""
    import torch
    from torch import nn

    from clamber_dynamics.networks import FusedNetworks, load_category

    stored = torch.load(SHIPPED / "category_3.pt", map_location="cpu", weights_only=True)
    model = load_category(SHIPPED, 3, "talos")
    for net in ("classifier", "regressor"):
        state = getattr(model, net).state_dict()
        assert set(state) == set(stored[net])
        for name, value in stored[net].items():
            assert state[name].device.type == "cpu" and state[name].dtype == torch.float32
            assert torch.equal(state[name], value.float()), (net, name)
    layers = FusedNetworks({3: model}).layers[3]
    linear = {net: [m for m in getattr(model, net).body if isinstance(m, nn.Linear)] for net in ("classifier", "regressor")}
    assert torch.equal(layers.w_in[:, :256], linear["classifier"][0].weight.t())
    assert torch.equal(layers.w_in[:, 256:], linear["regressor"][0].weight.t())
    for k, (w, b) in enumerate(layers.hidden, start=1):
        for side, net in enumerate(("classifier", "regressor")):
            assert torch.equal(w[side], linear[net][k].weight.t()) and torch.equal(b[side, 0], linear[net][k].bias)
    assert torch.equal(layers.w_out[0, :, :1], linear["classifier"][-1].weight.t()) and not layers.w_out[0, :, 1:].any()
    assert torch.equal(layers.w_out[1], linear["regressor"][-1].weight.t())
