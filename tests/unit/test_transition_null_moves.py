"""Contact projection (Fig. 3.1) proposes no null move: a step or palm move onto the pose already held."""
from __future__ import annotations

import pytest

from clamber.builtin.transition import ContactProjection
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.model.types import FEET, HANDS, ActionType, State
from clamber.registry import build_registry
from clamber.scenes import load_scene
from clamber.validate.structure import same_pose      # the validator's own "unchanged contact"


@pytest.mark.parametrize("scene", ["flat", "rubble_corridor"])
def test_a_foot_placed_from_the_unchanged_other_foot_is_not_stepped_onto_itself(scene: str) -> None:
    context = PlanningContext(load_scene(scene), load_robot("talos"), 0, strategies=build_registry())
    model = ContactProjection(ContactProjection.Config(), context)
    start = State(context.environment.start)
    # every first step of either foot, then a state where that foot may move again while the other foot is
    # unchanged (as after a palm transition): its step set from the same standing foot contains its own pose
    checked = 0
    for first in model.candidates(start):
        if first.action.end_effector not in FEET or first.action.type is not ActionType.MOVE:
            continue
        foot = first.action.end_effector
        again = State(first.child.stance, last_moved=HANDS[0])
        held = again.stance[foot]
        for step in model.candidates(again):
            if step.action.end_effector == foot and step.action.type is ActionType.MOVE:
                moved = step.child.stance[foot]
                assert not same_pose(moved, held), (foot, held.position)
                checked += 1
        if checked > 200:
            break
    assert checked > 0


def test_a_hand_in_contact_is_not_moved_onto_its_own_contact() -> None:
    context = PlanningContext(load_scene("rubble_corridor"), load_robot("talos"), 0, strategies=build_registry())
    model = ContactProjection(ContactProjection.Config(), context)
    start = State(context.environment.start)
    added = [t for t in model.candidates(start) if t.action.end_effector in HANDS and t.action.type is ActionType.ADD]
    assert added, "the corridor's walls are within palm reach of the start"
    checked = 0
    for first in added:
        hand = first.action.end_effector
        again = State(first.child.stance, last_moved=FEET[0])     # the torso and shoulders have not moved
        held = again.stance[hand]
        moves = [t for t in model.candidates(again)
                 if t.action.end_effector == hand and t.action.type is ActionType.MOVE]
        assert not any(same_pose(t.child.stance[hand], held) for t in moves)
        checked += len(moves)
    assert checked > 0
