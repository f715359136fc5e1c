"""Contract checks of the typed state extensions and of the learned-model and motion interfaces.

* :func:`check_state_extensions` — a strategy attaches exactly what it
  declares in ``extensions``, with the declared types, and every value
  documents itself as JSON (SPEC §2 stance fields, plan blocks).
* :func:`check_dynamics_model` — a :class:`~clamber.interfaces.DynamicsModel`
  is batched, row-independent, deterministic, and starts each transition from
  the parent's :data:`~clamber.model.extensions.COM_STATE` (nominal at rest
  when absent).
* :func:`check_motion_generator` — a :class:`~clamber.interfaces.MotionGenerator`
  returns a trajectory whose frames are consistent with the contact sequence.
"""
from __future__ import annotations

import json
import time
from typing import Any, Hashable, Sequence

import numpy as np

from clamber.interfaces import (
    DynamicsModel,
    EdgeCost,
    FeasibilityChecker,
    Heuristic,
    JointTrajectory,
    MotionGenerator,
    PlanningContext,
    TIME_LIMIT,
    Strategy,
    TransitionDynamics,
    TransitionModel,
)
from clamber.model.extensions import COM_STATE, STANCE_FIELDS_RESERVED, CentroidalState, StateExtension
from clamber.model.types import Action, Stance, State, Transition
from clamber.physics.centroidal import nominal_com
from clamber.testing.strategies import sample_transitions


def _run(strategy: Strategy, context: PlanningContext) -> list[State]:
    """Exercise a strategy through its interface; the states it could have attached values to."""
    transitions = sample_transitions(context)
    if isinstance(strategy, TransitionModel):
        start = State(context.environment.start)
        children = [t.child for t in strategy.candidates(start)]
        return [start, *children, *(t.child for c in children[:3] for t in strategy.candidates(c))]
    if isinstance(strategy, FeasibilityChecker):
        strategy.reject(transitions)
    elif isinstance(strategy, EdgeCost):
        strategy.terms(transitions)
    elif isinstance(strategy, Heuristic):
        strategy.estimate([t.child for t in transitions])
    else:
        raise AssertionError(f"{type(strategy).__name__}: extensions are checked for transition models, "
                             "checkers, edge costs and heuristics")
    return list({id(s): s for t in transitions for s in (t.parent, t.child)}.values())


def check_state_extensions(cls: type[Strategy], context: PlanningContext) -> None:
    """The strategy's ``extensions`` declaration holds: declared, attached, typed, keyed and documented.

    Every declared item is a :class:`StateExtension` with a unique name; on a
    small scene the strategy attaches each declared extension to at least one
    state and nothing undeclared; ``in_key`` values give the same hashable
    key twice; ``stance_fields`` give JSON fields other than ``contacts`` and
    ``plan_block`` JSON.
    """
    declared = cls.extensions
    assert isinstance(declared, tuple), f"{cls.__name__}.extensions must be a tuple"
    assert all(isinstance(e, StateExtension) for e in declared), f"{cls.__name__}.extensions: StateExtension only"
    names = [e.name for e in declared]
    assert len(set(names)) == len(names), f"{cls.__name__}.extensions: duplicate names {names}"
    states = _run(cls(cls.Config(), context), context)
    seen: dict[StateExtension[Any], list[Any]] = {}
    for state in states:
        for extension, value in state.values.items():
            assert extension in declared, f"{cls.__name__} attached undeclared extension {extension.name!r}"
            assert isinstance(value, extension.type), extension.name
            seen.setdefault(extension, []).append(value)
    for extension in declared:
        assert extension in seen, f"{cls.__name__} declares {extension.name!r} but attached it to no state"
        for value in seen[extension][:20]:
            if extension.in_key:
                assert extension.key is not None
                first: Hashable = extension.key(value)
                assert hash(first) == hash(extension.key(value)) and first == extension.key(value), extension.name
            if extension.stance_fields is not None:
                fields = dict(extension.stance_fields(value))
                assert not set(fields) & set(STANCE_FIELDS_RESERVED), f"{extension.name} writes {fields.keys()}"
                json.dumps(fields, allow_nan=False)
        if extension.plan_block is not None:
            json.dumps(extension.plan_block([None, *seen[extension][:20]]), allow_nan=False)


def _rows(a: TransitionDynamics, rows: Sequence[int]) -> list[np.ndarray]:
    return [np.asarray(getattr(a, k))[list(rows)] for k in ("probability", "objective", "com", "com_velocity")]


def _same(a: Sequence[np.ndarray], b: Sequence[np.ndarray], atol: float) -> bool:
    return all(np.allclose(x, y, rtol=1e-5, atol=atol) for x, y in zip(a, b))


def check_dynamics_model(model: DynamicsModel, context: PlanningContext, atol: float = 1e-5) -> None:
    """The :class:`DynamicsModel` contract on the sample transitions of ``context``'s scene.

    Shapes and ranges (P ∈ [0, 1], objective ≥ 0, finite CoM state);
    deterministic; a subset of the batch gives the same rows (``atol`` for
    float32 networks); an empty batch gives empty arrays; a parent carrying
    the nominal CoM at rest as its ``COM_STATE`` gives the predictions of a
    parent carrying none, and a parent pushed at 1 m/s changes them.
    """
    transitions = sample_transitions(context)
    n = len(transitions)
    out = model.predict(transitions)
    assert isinstance(out, TransitionDynamics), type(out).__name__
    probability, objective = np.asarray(out.probability), np.asarray(out.objective)
    assert probability.shape == (n,) and objective.shape == (n,)
    assert np.asarray(out.com).shape == (n, 3) and np.asarray(out.com_velocity).shape == (n, 3)
    assert np.all((probability >= 0.0) & (probability <= 1.0)), "probabilities in [0, 1]"
    assert np.all(np.isfinite(objective)) and np.all(objective >= 0.0), "objective finite and >= 0"
    assert np.all(np.isfinite(out.com)) and np.all(np.isfinite(out.com_velocity))
    everything = range(n)
    assert _same(_rows(model.predict(transitions), everything), _rows(out, everything), 0.0), "deterministic"
    subset = list(range(0, n, 3))
    assert _same(_rows(model.predict([transitions[i] for i in subset]), range(len(subset))), _rows(out, subset),
                 atol), "a row must not depend on the rest of the batch"
    empty = model.predict([])
    assert np.asarray(empty.probability).shape == (0,) and np.asarray(empty.com).shape == (0, 3)

    def from_state(velocity: float) -> list[Transition]:
        parents: dict[int, State] = {}
        for t in transitions:
            if id(t.parent) not in parents:
                state = CentroidalState(nominal_com(t.parent.stance, context.robot), np.array([velocity, 0.0, 0.0]))
                parents[id(t.parent)] = t.parent.with_value(COM_STATE, state)
        return [Transition(parents[id(t.parent)], t.action, t.child) for t in transitions]

    assert _same(_rows(model.predict(from_state(0.0)), everything), _rows(out, everything), atol), \
        "a parent without COM_STATE must start at rest at the nominal CoM"
    assert not _same(_rows(model.predict(from_state(1.0)), everything), _rows(out, everything), atol), \
        "the parent's COM_STATE must enter the prediction"


def check_motion_generator(generator: MotionGenerator, stances: Sequence[Stance], actions: Sequence[Action]) -> None:
    """The :class:`MotionGenerator` contract on one contact sequence (``actions[k]``: stance k → k + 1).

    With a deadline already past, a sequence of at least one transition stops as ``failed`` with reason
    :data:`TIME_LIMIT` at a transition of the sequence.
    """
    if actions:
        stopped = generator.generate(stances, actions, deadline=time.monotonic() - 1.0)
        assert stopped.status == "failed" and stopped.reason == TIME_LIMIT, (stopped.status, stopped.reason)
        assert stopped.failed_transition is not None and 0 <= stopped.failed_transition < len(actions)
    result = generator.generate(stances, actions)
    assert isinstance(result, JointTrajectory), type(result).__name__
    assert result.status in ("ok", "failed"), result.status
    if result.status == "failed":
        assert result.reason and result.failed_transition is not None
        assert 0 <= result.failed_transition < max(len(actions), 1)
        return
    frames = len(result.q)
    assert frames and len(result.transition) == frames and len(result.in_contact) == frames
    assert result.transition[0] == -1 and sorted(set(result.transition)) == list(range(-1, len(actions)))
    assert all(a <= b for a, b in zip(result.transition, result.transition[1:])), "frames in transition order"
    assert len({np.asarray(q).shape for q in result.q}) == 1 and np.all(np.isfinite(np.asarray(result.q)))
    for k, held in zip(result.transition, result.in_contact):
        assert set(held) <= set(stances[max(k, 0)].end_effectors), (k, held)


__all__ = ["check_dynamics_model", "check_motion_generator", "check_state_extensions"]
