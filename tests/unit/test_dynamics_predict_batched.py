"""The batched ``LearnedDynamics.predict`` against a per-edge reference written here (§6.5–6.6, Fig. 6.4).

The reference does, one transition at a time, what the module docstring of
:mod:`clamber_dynamics.categories` defines, with its own arithmetic (scipy's
Z-Y-X Euler angles, explicit frame changes): the parent's reference frame
(feet mid-point, mean heading), the mirror of right-side moves, the palm
encoding, the inputs in canonical order, then the category's two torch
modules (``CategoryModel.predict``, as training evaluates them) and the
outputs back to the world frame. The batched path (one encoding pass per
parent, one fused float32 pass per category, one product back to the world)
must agree with it to float32 rounding on random edges of every category,
one parent per batch and several parents mixed.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from clamber.model.extensions import COM_STATE, CentroidalState
from clamber.model.geometry import frame_from_normal_and_heading, frame_from_normal_up
from clamber.model.robot import load_robot
from clamber.model.types import (FEET, HANDS, LEFT_FOOT, LEFT_HAND, RIGHT_FOOT, RIGHT_HAND, Action, ActionType,
                                 Contact, Stance, State, Transition)
from clamber.physics.centroidal import nominal_com
from clamber_dynamics.categories import CATEGORIES, DIMENSIONS, PALM_ENCODING, category_of
from clamber_dynamics.model import LearnedDynamics

ROBOT = load_robot("talos")
MIRROR = np.diag([1.0, -1.0, 1.0])
SWAP = {LEFT_FOOT: RIGHT_FOOT, RIGHT_FOOT: LEFT_FOOT, LEFT_HAND: RIGHT_HAND, RIGHT_HAND: LEFT_HAND}


def _foot(rng: np.random.Generator, ee: str, around: np.ndarray, heading: float) -> Contact:
    side = 1.0 if ee == LEFT_FOOT else -1.0
    offset = np.array([-np.sin(heading), np.cos(heading), 0.0]) * side * rng.uniform(0.08, 0.16)
    position = around + offset + np.array([*rng.normal(0.0, 0.05, 2), rng.uniform(-0.05, 0.05)])
    normal = np.array([*rng.normal(0.0, 0.15, 2), 1.0])
    return Contact(ee, position, frame_from_normal_and_heading(normal / np.linalg.norm(normal),
                                                               heading + rng.normal(0.0, 0.2)), 0)


def _palm(rng: np.random.Generator, ee: str, around: np.ndarray, heading: float) -> Contact:
    side = 1.0 if ee == LEFT_HAND else -1.0
    lateral = np.array([-np.sin(heading), np.cos(heading), 0.0]) * side
    position = around + lateral * rng.uniform(0.4, 0.7) + np.array([*rng.normal(0.0, 0.1, 2), rng.uniform(0.9, 1.3)])
    normal = -lateral + rng.normal(0.0, 0.2, 3)
    return Contact(ee, position, frame_from_normal_up(normal / np.linalg.norm(normal)), 0)


def _random_batch(rng: np.random.Generator) -> list[Transition]:
    """Every move, add and break out of a random parent stance (random feet, palms, CoM state)."""
    heading = rng.uniform(-np.pi, np.pi)
    around = np.array([*rng.uniform(-2.0, 2.0, 2), rng.uniform(-0.2, 0.2)])
    contacts = {ee: _foot(rng, ee, around, heading) for ee in FEET}
    for ee in HANDS:
        if rng.random() < 0.5:
            contacts[ee] = _palm(rng, ee, around, heading)
    stance = Stance(contacts)
    values = {}
    if rng.random() < 0.7:
        values[COM_STATE] = CentroidalState(nominal_com(stance, ROBOT) + rng.normal(0.0, 0.05, 3),
                                            rng.normal(0.0, 0.2, 3))
    parent = State(stance, values=values)
    step = np.array([np.cos(heading), np.sin(heading), 0.0])
    out = []
    for ee in FEET:
        moved = _foot(rng, ee, around + step * rng.uniform(0.1, 0.4), heading + rng.normal(0.0, 0.2))
        out.append(Transition(parent, Action(ee, ActionType.MOVE), State(stance.replace(moved), ee)))
    for ee in HANDS:
        placed = _palm(rng, ee, around + step * rng.uniform(0.0, 0.4), heading)
        if ee in stance:
            out.append(Transition(parent, Action(ee, ActionType.MOVE), State(stance.replace(placed), ee)))
            out.append(Transition(parent, Action(ee, ActionType.BREAK), State(stance.without(ee), ee)))
        else:
            out.append(Transition(parent, Action(ee, ActionType.ADD), State(stance.replace(placed), ee)))
    rng.shuffle(out)
    return out


def _reference_edge(dynamics: LearnedDynamics, t: Transition) -> tuple[int, float, float, np.ndarray, np.ndarray]:
    """Category, probability, objective, world CoM and velocity of one transition (module docstring)."""
    parent, ee, kind = t.parent.stance, t.action.end_effector, t.action.type
    category = category_of(parent, ee, kind)
    origin = (parent[LEFT_FOOT].position + parent[RIGHT_FOOT].position) / 2.0
    yaw = parent.heading
    world = Rotation.from_euler("z", yaw).as_matrix()
    mirror = MIRROR if ee in (RIGHT_FOOT, RIGHT_HAND) else np.eye(3)

    def pose(contact: Contact) -> np.ndarray:
        local = mirror @ world.T @ contact.rotation @ mirror
        if contact.end_effector in HANDS:
            local = local @ PALM_ENCODING
        yaw_pitch_roll = Rotation.from_matrix(local).as_euler("ZYX")
        return np.concatenate([mirror @ world.T @ (contact.position - origin), yaw_pitch_roll[::-1]])

    shown = [SWAP[c] if ee in (RIGHT_FOOT, RIGHT_HAND) else c for c in (LEFT_FOOT, RIGHT_FOOT, LEFT_HAND, RIGHT_HAND)]
    rows = [pose(parent[c]) for c in shown if c in parent]
    if kind is not ActionType.BREAK:
        rows.append(pose(t.child.stance[ee]))
    state = t.parent.get(COM_STATE)
    com = nominal_com(parent, ROBOT) if state is None else state.com
    velocity = np.zeros(3) if state is None else state.com_velocity
    rows.append(np.concatenate([mirror @ world.T @ (com - origin), mirror @ world.T @ velocity]))
    x = np.concatenate(rows)
    assert len(x) == DIMENSIONS[category]
    p, y = dynamics.models[category].predict(x[None, :])
    y = y[0]
    return (category, float(p[0]), max(float(y[0]), 0.0), world @ mirror @ y[1:4] + origin, world @ mirror @ y[4:7])


def _reference(dynamics: LearnedDynamics, transitions: list[Transition]) -> dict[str, np.ndarray]:
    columns = list(zip(*(_reference_edge(dynamics, t) for t in transitions)))
    return {key: np.array(column) for key, column in
            zip(("categories", "probability", "objective", "com", "com_velocity"), columns)}


def _close(got: np.ndarray, expected: np.ndarray, rtol: float = 1e-5) -> bool:
    """Equal to float32 rounding, relative to each value and to the column's largest value in the batch."""
    scale = np.max(np.abs(expected), axis=0, keepdims=True)
    return bool(np.all(np.abs(got - expected) <= rtol * (np.abs(expected) + scale) + 1e-9))


@pytest.fixture(scope="module")
def dynamics() -> LearnedDynamics:
    return LearnedDynamics(ROBOT)


@pytest.fixture(scope="module")
def batches() -> list[list[Transition]]:
    rng = np.random.default_rng(20261215)
    return [_random_batch(rng) for _ in range(30)]


def _assert_agrees(got, expected: dict[str, np.ndarray], threshold: float) -> None:  # type: ignore[no-untyped-def]
    assert np.array_equal(got.categories, expected["categories"])
    np.testing.assert_allclose(got.probability, expected["probability"], rtol=0.0, atol=1e-5)
    for key in ("objective", "com", "com_velocity"):
        assert _close(getattr(got, key), expected[key]), key
    borderline = np.abs(expected["probability"] - threshold) < 1e-5
    assert np.array_equal(got.feasible[~borderline], expected["probability"][~borderline] >= threshold)


def test_batched_predict_equals_the_per_edge_reference_on_random_edges(batches, dynamics) -> None:  # type: ignore[no-untyped-def]
    seen = set()
    for batch in batches:
        got = dynamics.predict(batch)
        _assert_agrees(got, _reference(dynamics, batch), dynamics.threshold)
        seen |= set(got.categories.tolist())
    assert seen == set(CATEGORIES)


def test_several_parents_in_one_call_equal_the_reference(batches, dynamics) -> None:  # type: ignore[no-untyped-def]
    mixed = [t for batch in batches[:8] for t in batch]
    np.random.default_rng(1).shuffle(mixed)                       # parents interleaved
    calls = dynamics.calls
    got = dynamics.predict(mixed)
    assert dynamics.calls - calls == len(set(got.categories.tolist()))     # one network call per category
    _assert_agrees(got, _reference(dynamics, mixed), dynamics.threshold)
