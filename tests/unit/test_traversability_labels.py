"""Alg. 4 ground truth of clamber_traversability: |Γ+| by PFS composed through the registry."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.formats.environment import environment_from_document
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.model.types import FEET, HANDS, State
from clamber.registry import build_registry
from clamber.scenes._build import box_top, document, foot_stance, goal, ground, vertical_wall, wall
from clamber_traversability.labels import (LabelSettings, ModeTransitions, feasible_combinations, goal_height,
                                          label)

REGISTRY = build_registry()
#: a small step model for Γ (3 pairs: side by side, either foot 0.2 m ahead) so that a label is 3 PFS runs
SMALL = LabelSettings(max_expansions=40, steps=((0.0, 0.2, 0.0), (0.2, 0.2, 0.0)))


def context(*surfaces) -> PlanningContext:  # type: ignore[no-untyped-def]
    env = environment_from_document(document("t", list(surfaces), foot_stance(), goal(0.0, 0.0, 0.0)))
    return PlanningContext(env, load_robot("talos"), 0, strategies=REGISTRY)


FLOOR = ground(box_top(-2.0, 2.0, -2.0, 2.0))


def test_feasible_combinations_are_the_eq_5_5_pairs_on_the_ground() -> None:
    open_floor = context(FLOOR)
    starts = feasible_combinations(open_floor, np.array([0.3, -0.2, math.radians(30)]))
    assert len(starts) == 111
    middle = np.array([s.feet_midpoint for s in starts])
    assert np.allclose(middle[:, :2], [0.3, -0.2], atol=1e-9)
    assert np.allclose([s.heading for s in starts], math.radians(30))
    # half the floor gone: a window on its edge keeps only the pairs with both feet on it
    half = context(ground(box_top(-2.0, 0.0, -2.0, 2.0)))
    kept = feasible_combinations(half, np.zeros(3))
    assert 0 < len(kept) < 111 and all(s[f].position[0] <= 0.0 + 0.06 for s in kept for f in FEET)
    assert feasible_combinations(half, np.array([1.0, 0.0, 0.0])) == []


def test_labels_on_an_open_floor_and_over_a_gap() -> None:
    result = label(context(FLOOR), np.zeros(3), np.array([0.15, 0.0]), 0, SMALL)
    assert result == (3, 3, 3) and result.estimate == 3.0
    # the next cell lies over a 1.1 m gap: no surface there, no useful start
    gap = context(ground(box_top(-2.0, 0.1, -2.0, 2.0)), ground(box_top(1.2, 3.0, -2.0, 2.0)))
    assert label(gap, np.zeros(3), np.array([0.3, 0.0]), 0, SMALL) == (0, 3, 3)


def test_the_goal_height_over_a_seam_between_two_surfaces() -> None:
    """A target over a 0.04 m seam between a floor at 0 and one at 0.1 m takes their median; far from both, none."""
    seam = context(ground(box_top(-2.0, 0.0, -2.0, 2.0)), ground(box_top(0.04, 2.0, -2.0, 2.0, 0.1)))
    index = seam.environment.index
    assert goal_height(index, np.array([-0.5, 0.0]), 0.075) == pytest.approx(0.0)
    assert goal_height(index, np.array([0.5, 0.0]), 0.075) == pytest.approx(0.1)
    assert goal_height(index, np.array([0.02, 0.0]), 0.075) == pytest.approx(0.05)
    assert goal_height(index, np.array([5.0, 0.0]), 0.075) is None
    # a 0.1 m seam at one height: the feet straddle it and reach the cell over it
    flat_seam = context(ground(box_top(-2.0, 0.1, -2.0, 2.0)), ground(box_top(0.2, 2.0, -2.0, 2.0)))
    assert label(flat_seam, np.zeros(3), np.array([0.15, 0.0]), 0, SMALL).useful > 0


def test_the_mode_restricts_the_palms() -> None:
    walls = context(FLOOR, wall(vertical_wall(-1.0, 1.0, 0.6, 0.5, 2.5, -1.0)),
                    wall(vertical_wall(-1.0, 1.0, -0.6, 0.5, 2.5, 1.0)))
    inner = REGISTRY.build("transition", {"name": "contact_projection"}, walls)
    start = State(walls.environment.start)
    everything = {t.action.end_effector for t in inner.candidates(start)}
    assert set(HANDS) <= everything
    for hands, limit in (((), 8), ((HANDS[0],), 3), (HANDS, 100)):
        moved = [t.action.end_effector for t in ModeTransitions(inner, hands, limit).candidates(start)]
        assert set(moved) == set(FEET) | set(hands)
        assert sum(m in HANDS for m in moved) <= limit
        assert ModeTransitions(inner, hands, limit).stride_max() == inner.stride_max()


def test_labels_need_the_registry() -> None:
    bare = PlanningContext(context(FLOOR).environment, load_robot("talos"), 0)
    with pytest.raises(ValueError, match="registry"):
        label(bare, np.zeros(3), np.array([0.15, 0.0]), 0, SMALL)
