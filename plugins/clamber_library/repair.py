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

The repairs of one environment share a :class:`StepCache`: the transition
model's steps from a state and the checkers' verdict on a transition, both by
the exact contacts (bit for bit), so a state or a step that several candidates
of Alg. 3's order reach (the start stance at least; plans of one cluster often
share their first replacements) is expanded and checked once. A cached verdict
is the one the checkers gave that very transition, so a repaired plan is the
one an uncached repair finds.

The cache also keeps the repairs' dead ends: the adapted contacts of the steps
for which no feasible way was found (neither the contact itself nor any
replacement within ``radius``). On Ch. IV's environments a dead end is mostly
a place, not a state: the footprint and collision tests that reject every
placement around it (the checkers' reasons at dead ends: ~90 % collision or
footprint) do not depend on the other contacts. RA tries a candidate that
places a contact near a known dead end after the others
(:meth:`StepCache.near_dead_end`, :mod:`clamber_library.planner`); it still
tries it.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from clamber.interfaces import FeasibilityChecker, TransitionModel
from clamber.model.robot import RobotModel
from clamber.model.types import FEET, Action, ActionType, Contact, Environment, Stance, State, Transition

W_R = 0.5
"""w_r of Eq. 4.2 (m)."""
NUDGES = np.array([(dx, dy, math.radians(dt)) for dx in (0.0, -0.03, 0.03, -0.06, 0.06)
                   for dy in (0.0, -0.03, 0.03, -0.06, 0.06) for dt in (0.0, -10.0, 10.0)])[1:]
"""Offsets (m, m, rad) of a foot's nearby placements in its own frame (x, y, yaw), the unchanged one left out."""
ALTERNATIVES = 2
"""Feasible replacements of one step kept for backtracking."""
BUDGET = 2
"""Steps a repair may try, per step of the plan."""


@dataclass(frozen=True)
class Effort:
    """How hard a repair searches: RA's anytime deepening raises it pass after pass (:mod:`clamber_library.planner`).

    Attributes
    ----------
    radius
        Contact distance (Eq. 4.2, m) within which a replacement of an infeasible step is looked for.
    alternatives
        Feasible replacements of one step kept for backtracking.
    budget
        Steps a repair may try, per step of the plan.
    nudge_reach
        The foot nudges are :data:`NUDGES` scaled by 1, 2, …, ``nudge_reach`` (offsets and yaw): 1 is
        up to 6 cm and 10°, 2 adds up to 12 cm and 20°.
    """

    radius: float
    alternatives: int = ALTERNATIVES
    budget: int = BUDGET
    nudge_reach: int = 1

    def deeper(self, level: int, radius_step: float) -> "Effort":
        """The effort of deepening pass ``level`` (0: this one): the radius grown by ``radius_step`` a level and
        the nudge reach multiplied by ``level + 1`` — what finds the plans the first pass missed — and from
        level 2 on the alternatives and the budget multiplied by ``level`` (they cost more than they find:
        on RA's tuning seeds, either one doubled alone found none of the plans a deeper pass found)."""
        more = max(1, level)
        return Effort(self.radius + level * radius_step, self.alternatives * more, self.budget * more,
                      self.nudge_reach * (level + 1))

    def summary(self) -> dict[str, float | int]:
        """This effort as plain values (for a plan's ``stats``)."""
        return {"radius": self.radius, "alternatives": self.alternatives, "budget": self.budget,
                "nudge_reach": self.nudge_reach}


def nudged_contacts(target: Contact, environment: Environment, robot: RobotModel,
                    reach: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The target foot moved by each of :data:`NUDGES` (scaled by 1, …, ``reach``) and placed on the
    surfaces (as a step is placed).

    Returns the positions (m×3), frames (m×3×3) and surfaces (m,) of the
    nudges that found a surface, in :data:`NUDGES` order, scale after scale.
    """
    from clamber_library.projection import place_feet

    nudges = np.concatenate([NUDGES * k for k in range(1, reach + 1)])
    yaw = math.atan2(target.rotation[1, 0], target.rotation[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    points = target.position + np.column_stack([c * nudges[:, 0] - s * nudges[:, 1],
                                                s * nudges[:, 0] + c * nudges[:, 1], np.zeros(len(nudges))])
    placed, frames, found = place_feet(points, yaw + nudges[:, 2], [target.end_effector] * len(nudges), environment,
                                       robot)
    kept = np.flatnonzero(found >= 0)
    return placed[kept], frames[kept], found[kept]


def contact_distance(contacts: Sequence[Contact], target: Contact) -> np.ndarray:
    """η of Eq. 4.2 from each contact to ``target`` (same end effector): |ΔX| + w_r (1 − |q·q'|).

    |q·q'| = cos(φ/2) for the angle φ between the frames, = √((1 + tr(RᵀR')) / 4): no quaternion is formed.
    """
    if not contacts:
        return np.zeros(0)
    return pose_distance(np.array([c.position for c in contacts]), np.array([c.rotation for c in contacts]), target)


def pose_distance(positions: np.ndarray, rotations: np.ndarray, target: Contact) -> np.ndarray:
    """:func:`contact_distance` of poses given as arrays (m×3 positions, m×3×3 rotations)."""
    if not len(positions):
        return np.zeros(0)
    trace = np.einsum("nij,ij->n", rotations, target.rotation)
    return np.linalg.norm(positions - target.position, axis=1) + \
        W_R * (1.0 - np.sqrt(np.clip((1.0 + trace) / 4.0, 0.0, 1.0)))


class StepCache:
    """The transition model's steps and the checkers' verdicts of one environment's repairs, by exact contacts.

    Valid for one environment, transition model and set of checkers (one
    :meth:`RetrieveAndAdapt.plan` call). A transition is keyed by its parent
    state (stance bit for bit, last moved) and the contact it places (bit for
    bit; none for a break): the child is the parent with that contact. A
    state that carries values its strategies attached (a dynamics model's CoM
    state, which a checker may read) is never cached, nor is a transition
    from it: only verdicts that depend on the stances alone (the quasi-static
    pipeline) are kept. ``hits`` counts the verdicts and expansions served
    from the cache.
    """

    def __init__(self) -> None:
        self._states: dict[int, tuple[State, tuple[Any, ...]]] = {}
        self._steps: dict[tuple[Any, ...], list[Transition]] = {}
        self._verdicts: dict[tuple[Any, ...], Transition | None] = {}   # the transition passed, or None
        self._dead_ends: dict[str, list[np.ndarray]] = {}   # per end effector: positions of dead-end contacts
        self.hits = 0

    def add_dead_end(self, contact: Contact) -> None:
        """Record ``contact`` as a step's target for which no feasible way was found."""
        self._dead_ends.setdefault(contact.end_effector, []).append(np.asarray(contact.position, dtype=float))

    @property
    def dead_ends(self) -> int:
        """How many dead ends were recorded."""
        return sum(len(points) for points in self._dead_ends.values())

    def near_dead_end(self, stances: Sequence[Stance], actions: Sequence[Action], distance: float,
                      count: int = 1) -> bool:
        """Whether the contacts the plan places (moves and adds) lie within ``distance`` (m) of at least
        ``count`` recorded dead ends of their end effectors (a dead end recorded twice counts twice)."""
        if distance <= 0.0 or not self._dead_ends:
            return False
        placed: dict[str, list[np.ndarray]] = {}
        for action, stance in zip(actions, stances[1:]):
            if action.type is not ActionType.BREAK and action.end_effector in self._dead_ends:
                placed.setdefault(action.end_effector, []).append(stance[action.end_effector].position)
        near = 0
        for ee, points in placed.items():
            gap = np.asarray(points)[:, None, :] - np.asarray(self._dead_ends[ee])[None, :, :]
            near += int(np.count_nonzero(np.einsum("pdk,pdk->pd", gap, gap) <= distance * distance))
            if near >= count:
                return True
        return False

    def _state_key(self, state: State) -> tuple[Any, ...] | None:
        """The exact key of ``state``; ``None`` (not cached) when it carries values."""
        if state.values:
            return None
        known = self._states.get(id(state))
        if known is not None and known[0] is state:
            return known[1]
        key = (tuple((ee, c.surface, c.position.tobytes(), c.rotation.tobytes())
                     for ee, c in state.stance.contacts.items()), state.last_moved)
        self._states[id(state)] = (state, key)
        return key

    def _key(self, transition: Transition) -> tuple[Any, ...] | None:
        parent = self._state_key(transition.parent)
        if parent is None:
            return None
        contact = transition.contact
        placed = None if contact is None else (contact.surface, contact.position.tobytes(), contact.rotation.tobytes())
        return parent, transition.action.end_effector, transition.action.type, placed

    def steps(self, state: State, transition: TransitionModel) -> list[Transition]:
        """``transition.candidates(state)``, computed once per exact stance and last moved end effector."""
        key = self._state_key(state)
        if key is None:
            return transition.candidates(state)
        found = self._steps.get(key)
        if found is None:
            found = self._steps[key] = transition.candidates(state)
        else:
            self.hits += 1
        return found

    def feasible(self, transitions: list[Transition], checkers: Sequence[FeasibilityChecker],
                 rejections: Counter[str]) -> list[Transition]:
        """:func:`feasible` with each transition checked once; ``rejections`` counts the fresh checks only.

        A transition seen before comes back as the object the checkers passed
        (with whatever they attached to its states).
        """
        keys = [self._key(t) for t in transitions]
        fresh = [k for k, key in enumerate(keys) if key is None or key not in self._verdicts]
        self.hits += len(transitions) - len(fresh)
        passed: set[int] = set()
        if fresh:
            passed = {id(t) for t in feasible([transitions[k] for k in fresh], checkers, rejections)}
            for k in fresh:
                if keys[k] is not None:
                    self._verdicts[keys[k]] = transitions[k] if id(transitions[k]) in passed else None
        out = []
        for t, key in zip(transitions, keys):
            if key is None:
                if id(t) in passed:
                    out.append(t)
            elif (kept := self._verdicts[key]) is not None:
                out.append(kept)
        return out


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
           transition: TransitionModel, checkers: Sequence[FeasibilityChecker], effort: Effort,
           rejections: Counter[str], cache: StepCache) -> tuple[list[Transition], bool]:
    """The feasible ways to take one step of the plan from ``state``, best first; whether they replace it.

    The adapted step itself when it is feasible (alone: it is kept), else up to ``effort.alternatives``
    feasible replacements within ``effort.radius`` of its contact, nearest first.
    """
    radius = effort.radius
    ee = action.end_effector
    child = state.stance.without(ee) if action.type is ActionType.BREAK else state.stance.replace(target[ee])
    kept = cache.feasible([Transition(state, action, State(child, ee))], checkers, rejections)
    if kept or action.type is ActionType.BREAK or radius <= 0.0:
        return kept, False
    options = [t for t in cache.steps(state, transition)
               if t.action.end_effector == ee and t.action.type is action.type]
    distance = contact_distance([t.child.stance[ee] for t in options], target[ee])
    nudges = nudged_contacts(target[ee], environment, robot, effort.nudge_reach) if ee in FEET else None
    if nudges is not None:   # their transitions are made only when checked
        distance = np.concatenate([distance, pose_distance(nudges[0], nudges[1], target[ee])])
    near = [int(i) for i in np.argsort(distance, kind="stable") if distance[i] <= radius]

    def step(i: int) -> Transition:
        if i < len(options):
            return options[i]
        k = i - len(options)
        contact = Contact(ee, nudges[0][k], nudges[1][k], int(nudges[2][k]))  # type: ignore[index]
        return Transition(state, action, State(state.stance.replace(contact), ee))

    found: list[Transition] = []
    for start in range(0, len(near), 16):   # check the nearest first, 16 at a time, until enough pass
        found += cache.feasible([step(i) for i in near[start:start + 16]], checkers, rejections)
        if len(found) >= effort.alternatives:
            break
    if not found:
        cache.add_dead_end(target[ee])
    return found[:effort.alternatives], True


class RepairStopped(Exception):
    """A repair stopped by its ``stop`` test (the planner's deadline or an interrupt): no verdict on the plan."""


def repair(stances: Sequence[Stance], actions: Sequence[Action], environment: Environment, robot: RobotModel,
           transition: TransitionModel, checkers: Sequence[FeasibilityChecker], radius: float | Effort,
           rejections: Counter[str], budget: int | None = None, cache: StepCache | None = None,
           stop: Callable[[], bool] | None = None) -> tuple[list[Transition], int] | None:
    """The adapted plan with its infeasible steps replaced (see the module docstring).

    A depth-first replay: at each step the adapted step when feasible, else its nearest feasible
    replacements in turn; a dead end (no feasible way, or the goal missed at the end) backtracks to
    the last replaced step's next alternative, for at most ``budget`` steps tried in all (default:
    the effort's budget times the plan's steps, so that a candidate that cannot be repaired fails fast
    and the next one of Alg. 3's order is tried). ``radius``: the repair radius (the default
    :class:`Effort` with it) or an :class:`Effort`.

    Returns
    -------
    ``(transitions, replaced)`` — the feasible transitions from the start stance and how many
    steps were replaced — or ``None`` when no replay within the budget reaches the goal.
    ``rejections`` counts the checkers' reasons. ``cache``: the environment's
    :class:`StepCache` shared by its repairs (default: one for this repair). ``stop``: asked before
    each step is expanded; when it says so the repair raises :class:`RepairStopped` (it has no verdict).
    """
    checkers = sorted(checkers, key=lambda c: c.cost_rank)
    cache = StepCache() if cache is None else cache
    targets = list(zip(actions, stances[1:]))
    effort = radius if isinstance(radius, Effort) else Effort(float(radius))
    budget = effort.budget * len(targets) if budget is None else budget
    path: list[Transition] = []
    choices: list[tuple[list[Transition], bool]] = []   # per step taken: the alternatives left, replaced?
    state, tried = State(environment.start), 0
    while True:
        if stop is not None and stop():
            raise RepairStopped(f"repair stopped after {tried} steps tried")
        if len(path) == len(targets):
            if environment.reached_goal(state.stance):
                return path, sum(replaced for _, replaced in choices)
            options: list[Transition] = []
        elif tried < budget:
            tried += 1
            options, replaced = _steps(state, *targets[len(path)], environment, robot, transition, checkers, effort,
                                       rejections, cache)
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


__all__ = ["ALTERNATIVES", "BUDGET", "NUDGES", "Effort", "RepairStopped", "StepCache", "contact_distance", "feasible",
           "nudged_contacts", "pose_distance", "repair"]
