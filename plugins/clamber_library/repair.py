"""Contact-space repair of an adapted plan: each step kept if feasible, else the nearest feasible PFS step.

The adaptations (:func:`clamber_library.adaptation.adapt`,
:func:`clamber_library.projection.project_sequence`) place every contact of a
retrieved plan without looking at the transitions. PFS's plans on Ch. IV's
environments are tight — a centimetre of rigid misalignment can put a link box
into a neighbouring tilted quadrilateral — and the seed repairs such plans with
the whole-body CES optimisation. This is the contact-space counterpart: the
plan is replayed step by step from the environment's start stance; a step whose
adapted contact passes the planner's feasibility checkers (the PFS pipeline) is
kept, otherwise it is replaced by the candidate that passes them and is
nearest to the adapted contact under the contact distance η of Eq. 4.2
(w_r = 0.5), within ``radius``: the candidates are the planner's transition
model's (the same end effector and action) and, for a foot, the adapted foot
nudged by up to 6 cm and 10° (:data:`NUDGES`) and placed as a step is placed. A break is kept when feasible. Every transition of a repaired plan
has passed the checkers; the plan must still reach the goal, and a replacement
that leads to a dead end is backtracked (depth first, a few alternatives per
step, a bounded number of steps tried).
"""
from __future__ import annotations

import math
from collections import Counter
from typing import Sequence

import numpy as np

from clamber.interfaces import FeasibilityChecker, TransitionModel
from clamber.model.robot import RobotModel
from clamber.model.types import FEET, Action, ActionType, Contact, Environment, Stance, State, Transition

W_R = 0.5
"""w_r of Eq. 4.2 (m)."""
NUDGES = np.array([(dx, dy, math.radians(dt)) for dx in (0.0, -0.03, 0.03, -0.06, 0.06)
                   for dy in (0.0, -0.03, 0.03, -0.06, 0.06) for dt in (0.0, -10.0, 10.0)])[1:]
"""Offsets (m, m, rad) of a foot's nearby placements in its own frame (x, y, yaw), the unchanged one left out."""
ALTERNATIVES = 3
"""Feasible replacements of one step kept for backtracking."""
BUDGET = 2
"""Steps a repair may try, per step of the plan."""


def nudged_feet(state: State, action: Action, target: Contact, environment: Environment,
                robot: RobotModel) -> list[Transition]:
    """The target foot moved by each of :data:`NUDGES` and placed on the surfaces (as a step is placed)."""
    from clamber_library.projection import place_feet

    yaw = math.atan2(target.rotation[1, 0], target.rotation[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    points = target.position + np.column_stack([c * NUDGES[:, 0] - s * NUDGES[:, 1],
                                                s * NUDGES[:, 0] + c * NUDGES[:, 1], np.zeros(len(NUDGES))])
    ee = action.end_effector
    placed, frames, found = place_feet(points, yaw + NUDGES[:, 2], [ee] * len(NUDGES), environment, robot)
    return [Transition(state, action, State(state.stance.replace(Contact(ee, placed[i], frames[i], int(found[i]))), ee))
            for i in np.flatnonzero(found >= 0)]


def contact_distance(contacts: Sequence[Contact], target: Contact) -> np.ndarray:
    """η of Eq. 4.2 from each contact to ``target`` (same end effector): |ΔX| + w_r (1 − |q·q'|).

    |q·q'| = cos(φ/2) for the angle φ between the frames, = √((1 + tr(RᵀR')) / 4): no quaternion is formed.
    """
    if not contacts:
        return np.zeros(0)
    positions = np.array([c.position for c in contacts])
    rotations = np.array([c.rotation for c in contacts])
    trace = np.einsum("nij,ij->n", rotations, target.rotation)
    return np.linalg.norm(positions - target.position, axis=1) + \
        W_R * (1.0 - np.sqrt(np.clip((1.0 + trace) / 4.0, 0.0, 1.0)))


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


def _steps(state: State, action: Action, target: Stance, environment: Environment, robot: RobotModel,
           transition: TransitionModel, checkers: Sequence[FeasibilityChecker], radius: float,
           rejections: Counter[str]) -> tuple[list[Transition], bool]:
    """The feasible ways to take one step of the plan from ``state``, best first; whether they replace it.

    The adapted step itself when it is feasible (alone: it is kept), else up to :data:`ALTERNATIVES`
    feasible replacements within ``radius`` of its contact, nearest first.
    """
    ee = action.end_effector
    child = state.stance.without(ee) if action.type is ActionType.BREAK else state.stance.replace(target[ee])
    kept = feasible([Transition(state, action, State(child, ee))], checkers, rejections)
    if kept or action.type is ActionType.BREAK or radius <= 0.0:
        return kept, False
    options = [t for t in transition.candidates(state) if t.action.end_effector == ee and t.action.type is action.type]
    if ee in FEET:
        options += nudged_feet(state, action, target[ee], environment, robot)
    distance = contact_distance([t.child.stance[ee] for t in options], target[ee])
    near = [options[i] for i in np.argsort(distance, kind="stable") if distance[i] <= radius]
    found: list[Transition] = []
    for start in range(0, len(near), 16):   # check the nearest first, 16 at a time, until enough pass
        found += feasible(near[start:start + 16], checkers, rejections)
        if len(found) >= ALTERNATIVES:
            break
    return found[:ALTERNATIVES], True


def repair(stances: Sequence[Stance], actions: Sequence[Action], environment: Environment, robot: RobotModel,
           transition: TransitionModel, checkers: Sequence[FeasibilityChecker], radius: float,
           rejections: Counter[str], budget: int | None = None) -> tuple[list[Transition], int] | None:
    """The adapted plan with its infeasible steps replaced (see the module docstring).

    A depth-first replay: at each step the adapted step when feasible, else its nearest feasible
    replacements in turn; a dead end (no feasible way, or the goal missed at the end) backtracks to
    the last replaced step's next alternative, for at most ``budget`` steps tried in all (default:
    :data:`BUDGET` times the plan's steps, so that a candidate that cannot be repaired fails fast
    and the next one of Alg. 3's order is tried).

    Returns
    -------
    ``(transitions, replaced)`` — the feasible transitions from the start stance and how many
    steps were replaced — or ``None`` when no replay within the budget reaches the goal.
    ``rejections`` counts the checkers' reasons.
    """
    checkers = sorted(checkers, key=lambda c: c.cost_rank)
    targets = list(zip(actions, stances[1:]))
    budget = BUDGET * len(targets) if budget is None else budget
    path: list[Transition] = []
    choices: list[tuple[list[Transition], bool]] = []   # per step taken: the alternatives left, replaced?
    state, tried = State(environment.start), 0
    while True:
        if len(path) == len(targets):
            if environment.reached_goal(state.stance):
                return path, sum(replaced for _, replaced in choices)
            options: list[Transition] = []
        elif tried < budget:
            tried += 1
            options, replaced = _steps(state, *targets[len(path)], environment, robot, transition, checkers, radius,
                                       rejections)
            if options:
                path.append(options[0])
                choices.append((options[1:], replaced))
                state = options[0].child
                continue
        else:
            return None
        while choices and not choices[-1][0]:   # back to the last step with an alternative left
            choices.pop()
            path.pop()
        if not choices:
            return None
        rest, replaced = choices[-1]
        path[-1] = rest[0]
        choices[-1] = (rest[1:], replaced)
        state = rest[0].child


__all__ = ["ALTERNATIVES", "BUDGET", "NUDGES", "contact_distance", "feasible", "nudged_feet", "repair"]
