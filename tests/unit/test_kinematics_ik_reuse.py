"""clamber_kinematics: reusing the problem's objects across candidates keeps every verdict (Ch. III §3.3; issue 10, target 5).

The checker keeps one placo solver for the whole problem and, per parent
state and moving end effector, one :class:`~clamber_kinematics.stances.Support`
and one lift-off configuration, which every sibling candidate shares. Its
verdicts on a fixed set of candidates (the start state's successors and
those of some of its children, one ``reject`` call per expansion, as the
planner makes them) must be those of a second checker that keeps nothing
between candidates: its per-move and start-state caches are emptied before
each candidate, so that each check builds its support, solves its lift-off
and, where needed, the parent's configuration again.
"""
from __future__ import annotations

from collections import Counter

import pytest

from clamber import testing
from clamber.interfaces import PlanningContext
from clamber.model.types import Transition
from clamber_kinematics.checker import Kinematics


@pytest.fixture(scope="module")
def context() -> PlanningContext:
    return testing.small_context("walk_flat_with_wall")


def _expansions(transitions: list[Transition]) -> list[list[Transition]]:
    """The candidates grouped by parent state, in order (one group per expansion)."""
    groups: list[list[Transition]] = []
    for t in transitions:
        if groups and groups[-1][0].parent is t.parent:
            groups[-1].append(t)
        else:
            groups.append([t])
    return groups


def test_reused_objects_give_the_verdicts_of_candidates_checked_alone(context) -> None:  # type: ignore[no-untyped-def]
    transitions = testing.sample_transitions(context, depth=2)
    groups = _expansions(transitions)
    assert len(groups) >= 3 and len({id(t.parent) for t in transitions}) == len(groups)
    shared = Kinematics(Kinematics.Config(), context)
    verdicts = [v for group in groups for v in shared.reject(group)]
    alone = Kinematics(Kinematics.Config(), context)
    solo = []
    for t in transitions:
        alone._moves.clear()
        alone._start.clear()
        solo.append(alone.check(t))
    assert solo == verdicts
    # the set exercises acceptance and rejection, and the sharing: fewer lift-off solves than candidates
    counts = Counter(verdicts)
    assert counts[None] > 0 and sum(counts.values()) - counts[None] > 0
    assert shared.solver.ik.solves < alone.solver.ik.solves
