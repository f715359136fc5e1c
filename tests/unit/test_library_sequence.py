"""Aligned contact sequences of Ch. IV §4.4.1 (clamber_library.sequence): convention, alignment, round trip."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.interfaces import LibraryPlan
from clamber.model.types import Contact, Stance
from clamber.testing.library import move_plan, stepping_problem
from clamber_library.distance import hausdorff
from clamber_library.sequence import (
    EFFECTORS,
    aligned_sequence,
    stance_documents,
    stances_from_sequence,
    transform_sequence,
    world_sequence,
    yaw_transform,
)

MOTIONS = [(0.0, 0.0, 0.0, 0.0), (2.5, -1.0, 0.4, 0.0), (0.0, 0.0, 0.0, 2.9), (-3.0, 7.0, -0.5, -1.3)]


def test_contacts_are_initial_feet_then_each_new_contact_in_order():
    _, plan = stepping_problem(2, steps=5, palm=True)
    seq = world_sequence(plan.stances)
    made = [a for a in plan.actions if a.type.value != "break"]
    assert len(seq) == 2 + len(made)
    assert [EFFECTORS[e] for e in seq.effectors] == ["left_foot", "right_foot"] + [a.end_effector for a in made]
    assert seq.start_feet == (0, 1)
    # every stance's contacts are the sequence's entries at its indices
    for stance, indices in zip(plan.stances, seq.stance_contacts):
        assert [EFFECTORS[seq.effectors[i]] for i in indices] == list(stance.end_effectors)
        for contact, index in zip(stance, indices):
            assert np.array_equal(seq.positions[index], contact.position)
    # the palm is held for two stances: one entry
    palm = EFFECTORS.index("left_hand")
    assert int(np.sum(seq.effectors == palm)) == 1


def test_aligned_frame_has_start_at_origin_and_goal_on_positive_x():
    _, plan = stepping_problem(4, steps=6)
    seq, transform = aligned_sequence(plan.stances)
    assert np.allclose(seq.start_point, 0.0, atol=1e-12)
    goal = seq.goal_point
    assert goal[0] > 0 and abs(goal[1]) < 1e-12
    start, end = plan.stances[0].feet_midpoint, plan.stances[-1].feet_midpoint
    assert seq.length == pytest.approx(math.hypot(*(end - start)[:2]), abs=1e-12)
    assert goal[0] == pytest.approx(seq.length, abs=1e-12)
    assert np.allclose(transform[:3, 3], start)


@pytest.mark.parametrize("motion", MOTIONS)
def test_rigidly_moved_plan_has_the_same_aligned_sequence(motion):
    _, plan = stepping_problem(7, steps=6, palm=True)
    seq, transform = aligned_sequence(plan.stances)
    moved_seq, moved_transform = aligned_sequence(move_plan(plan, *motion).stances)
    assert np.allclose(moved_seq.positions, seq.positions, atol=1e-9)
    assert np.allclose(moved_seq.rotations, seq.rotations, atol=1e-9)
    assert hausdorff(seq, moved_seq) == pytest.approx(0.0, abs=1e-9)
    assert np.allclose(moved_transform, yaw_transform(*motion) @ transform, atol=1e-9)


def test_stances_come_back_from_the_aligned_sequence():
    _, plan = stepping_problem(3, steps=5, palm=True)
    seq, transform = aligned_sequence(plan.stances)
    back = stances_from_sequence(seq, transform)
    assert len(back) == len(plan.stances)
    for original, rebuilt in zip(plan.stances, back):
        assert rebuilt.end_effectors == original.end_effectors
        for a, b in zip(original, rebuilt):
            assert np.allclose(a.position, b.position, atol=1e-12)
            assert np.allclose(a.rotation, b.rotation, atol=1e-12)
            assert a.surface == b.surface
    assert {c.surface for s in stances_from_sequence(seq, surfaces=[-1] * len(seq)) for c in s} == {-1}


def test_transform_sequence_is_the_rigid_motion_of_the_stances():
    _, plan = stepping_problem(5, steps=4)
    seq, _ = aligned_sequence(plan.stances)
    moved = transform_sequence(seq, 1.0, -2.0, 0.3, 0.8)
    bare = LibraryPlan(tuple(stances_from_sequence(seq)), (), "talos")
    expected = world_sequence(move_plan(bare, 1.0, -2.0, 0.3, 0.8).stances)
    assert np.allclose(moved.positions, expected.positions, atol=1e-12)
    assert np.allclose(moved.quaternions, expected.quaternions, atol=1e-9)


def test_plan_ending_where_it_starts_is_aligned_by_its_initial_heading():
    feet = {ee: Contact(ee, np.array([1.0, y, 0.2]), yaw_transform(0, 0, 0, 0.6)[:3, :3], 0)
            for ee, y in (("left_foot", 0.1), ("right_foot", -0.1))}
    palm = Contact("right_hand", np.array([1.2, -0.6, 1.1]), np.eye(3), 1)
    stances = [Stance(feet), Stance({**feet, "right_hand": palm}), Stance(feet)]
    seq, transform = aligned_sequence(stances)
    assert seq.length == 0.0
    assert math.atan2(transform[1, 0], transform[0, 0]) == pytest.approx(0.6)
    moved = [Stance({c.end_effector: Contact(c.end_effector, yaw_transform(0, 0, 0, 1.0)[:3, :3] @ c.position,
                                             yaw_transform(0, 0, 0, 1.0)[:3, :3] @ c.rotation, 0) for c in s})
             for s in stances]
    assert np.allclose(aligned_sequence(moved)[0].positions, seq.positions, atol=1e-9)


def test_a_stance_without_both_feet_is_refused():
    foot = Contact("left_foot", np.zeros(3), np.eye(3), 0)
    with pytest.raises(ValueError, match="both feet"):
        world_sequence([Stance({"left_foot": foot})])


def test_stance_documents_match_the_plan_writer():
    from clamber.formats.plan import stance_document

    _, plan = stepping_problem(6, steps=5, palm=True)
    batched = stance_documents(world_sequence(plan.stances))
    for entry, stance in zip(batched, plan.stances):
        expected = stance_document(stance)
        assert entry["contacts"].keys() == expected["contacts"].keys()
        for ee, contact in expected["contacts"].items():
            assert entry["contacts"][ee]["surface"] == contact["surface"]
            assert np.allclose(entry["contacts"][ee]["position"], contact["position"], atol=1e-15)
            assert np.allclose(entry["contacts"][ee]["quaternion"], contact["quaternion"], atol=1e-12)
