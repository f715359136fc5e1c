"""Contract checks of the strategy interfaces (transition model, checker, edge cost, heuristic).

The search contract is in :mod:`clamber.testing.search`.
"""
from __future__ import annotations

import numpy as np

from clamber.interfaces import (
    EdgeCost,
    FeasibilityChecker,
    Heuristic,
    PlanningContext,
    TransitionModel,
)
from clamber.model.types import FEET, ActionType, State, Transition


def small_context(scene: str = "walk_flat_with_wall", seed: int = 0, robot: str = "talos") -> PlanningContext:
    """A planning context on a small builtin scene with the default robot."""
    from clamber.model.robot import load_robot
    from clamber.scenes import load_scene

    return PlanningContext(load_scene(scene, seed), load_robot(robot), seed)


def sample_transitions(context: PlanningContext, depth: int = 2) -> list[Transition]:
    """Candidate transitions from the start state and a few of its children (default transition model)."""
    from clamber.builtin.transition import ContactProjection

    model = ContactProjection(ContactProjection.Config(), context)
    frontier = [State(context.environment.start)]
    out: list[Transition] = []
    for _ in range(depth):
        level: list[Transition] = []
        for state in frontier:
            level.extend(model.candidates(state))
        out.extend(level)
        frontier = [t.child for t in level[:: max(1, len(level) // 4)]]
    return out


def check_transition_model(cls: type[TransitionModel], context: PlanningContext) -> None:
    model = cls(cls.Config(), context)
    start = State(context.environment.start)
    candidates = model.candidates(start)
    assert candidates, "no candidates from the start stance of a walkable scene"
    for t in candidates:
        assert isinstance(t, Transition) and t.parent is start
        child = t.child.stance
        assert all(f in child for f in FEET), "every stance holds both feet"
        changed = {ee for ee in set(child.end_effectors) | set(start.stance.end_effectors)
                   if ee not in child or ee not in start.stance
                   or child[ee].key() != start.stance[ee].key()}
        assert changed <= {t.action.end_effector}, f"{t.action} changed {changed}"
        assert t.child.last_moved == t.action.end_effector
        if t.action.type is ActionType.BREAK:
            assert t.action.end_effector not in child
        else:
            assert t.action.end_effector in child
    again = model.candidates(candidates[0].child)
    assert all(t.action.end_effector != candidates[0].action.end_effector for t in again), \
        "the end effector that moved last must not move again straight away"


def check_feasibility_checker(cls: type[FeasibilityChecker], context: PlanningContext) -> None:
    checker = cls(cls.Config(), context)
    transitions = sample_transitions(context)
    verdicts = checker.reject(transitions)
    assert len(verdicts) == len(transitions)
    for v in verdicts:
        assert v is None or (isinstance(v, str) and (not cls.reasons or v in cls.reasons)), v
    assert checker.reject(transitions) == verdicts, "checks must be deterministic"
    assert checker.reject([]) == []
    assert any(v is None for v in verdicts), "rejects every candidate of an easy scene"


def check_edge_cost(cls: type[EdgeCost], context: PlanningContext) -> None:
    cost = cls(cls.Config(), context)
    transitions = sample_transitions(context)
    terms = cost.terms(transitions)
    assert terms, "at least one cost term"
    for name, values in terms.items():
        values = np.asarray(values, dtype=float)
        assert values.shape == (len(transitions),), name
        assert np.all(np.isfinite(values)) and np.all(values >= 0.0), f"term {name} must be finite and >= 0"


def check_heuristic(cls: type[Heuristic], context: PlanningContext) -> None:
    heuristic = cls(cls.Config(), context)
    states = [t.child for t in sample_transitions(context)] + [State(context.environment.start)]
    values = np.asarray(heuristic.estimate(states), dtype=float)
    assert values.shape == (len(states),)
    assert np.all(values >= 0.0) and not np.any(np.isnan(values))
    assert np.allclose(values, heuristic.estimate(states)), "estimates must be deterministic"
