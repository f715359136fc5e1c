"""Contact-space repair of an adapted plan: each step kept if feasible, else the nearest feasible PFS step.

The adaptations (:func:`clamber_library.adaptation.adapt`,
:func:`clamber_library.projection.project_sequence`) place every contact of a
retrieved plan without looking at the transitions. PFS's plans on Ch. IV's
environments are tight — a centimetre of rigid misalignment can put a link box
into a neighbouring tilted quadrilateral — and the seed repairs such plans with
the whole-body CES optimisation. This is the contact-space counterpart: the
plan is replayed step by step from the environment's start stance; a step whose
adapted contact passes the planner's feasibility checkers (the PFS pipeline) is
kept, otherwise it is replaced by the candidate of the planner's transition
model (the same end effector and action) that passes them and is nearest to the
adapted contact under the contact distance η of Eq. 4.2 (w_r = 0.5), within
``radius``. A break is kept when feasible. Every transition of a repaired plan
has passed the checkers; the plan must still reach the goal.
"""
from __future__ import annotations

from collections import Counter
from typing import Any, Sequence

import numpy as np

from clamber.interfaces import FeasibilityChecker, TransitionModel
from clamber.model.types import Action, ActionType, Contact, Environment, Stance, State, Transition

W_R = 0.5
"""w_r of Eq. 4.2 (m)."""


def contact_distance(contacts: Sequence[Contact], target: Contact) -> np.ndarray:
    """η of Eq. 4.2 from each contact to ``target`` (same end effector): |ΔX| + w_r (1 − |q·q'|)."""
    if not contacts:
        return np.zeros(0)
    positions = np.array([c.position for c in contacts])
    quaternions = np.array([c.quaternion for c in contacts])
    return np.linalg.norm(positions - target.position, axis=1) + W_R * (1.0 - np.abs(quaternions @ target.quaternion))


def feasible(transitions: list[Transition], checkers: Sequence[FeasibilityChecker],
             rejections: Counter[str]) -> list[Transition]:
    """The transitions every checker accepts, cheapest checker first (as PFS filters an expansion)."""
    alive = transitions
    for checker in checkers:
        if not alive:
            break
        verdicts = checker.reject(alive)
        for reason in verdicts:
            if reason is not None:
                rejections[str(reason)] += 1
        alive = [t for t, reason in zip(alive, verdicts) if reason is None]
    return alive


def repair(stances: Sequence[Stance], actions: Sequence[Action], environment: Environment,
           transition: TransitionModel, checkers: Sequence[FeasibilityChecker], radius: float,
           rejections: Counter[str]) -> tuple[list[Transition], int] | None:
    """The adapted plan with each infeasible step replaced (see the module docstring).

    Returns
    -------
    ``(transitions, replaced)`` — the feasible transitions from the start stance and how many
    steps were replaced — or ``None`` when a step has no feasible replacement within ``radius``
    or the repaired plan misses the goal. ``rejections`` counts the checkers' reasons.
    """
    checkers = sorted(checkers, key=lambda c: c.cost_rank)
    state = State(environment.start)
    out: list[Transition] = []
    replaced = 0
    for action, target in zip(actions, stances[1:]):
        ee = action.end_effector
        if action.type is ActionType.BREAK:
            kept = feasible([Transition(state, action, State(state.stance.without(ee), ee))], checkers, rejections)
        else:
            kept = feasible([Transition(state, action, State(state.stance.replace(target[ee]), ee))], checkers,
                            rejections)
        if not kept and action.type is not ActionType.BREAK and radius > 0.0:
            options = [t for t in transition.candidates(state)
                       if t.action.end_effector == ee and t.action.type is action.type]
            distance = contact_distance([t.child.stance[ee] for t in options], target[ee])
            near = [options[i] for i in np.argsort(distance, kind="stable") if distance[i] <= radius]
            kept = feasible(near, checkers, rejections)[:1]
            replaced += bool(kept)
        if not kept:
            return None
        out.append(kept[0])
        state = kept[0].child
    if not environment.reached_goal(state.stance):
        return None
    return out, replaced


__all__ = ["contact_distance", "feasible", "repair"]
