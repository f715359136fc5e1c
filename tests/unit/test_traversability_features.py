"""Ch. V features (Eqs. 5.5–5.7, Alg. 5) of clamber_traversability on hand-built environments."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.formats.environment import environment_from_document
from clamber.scenes._build import box_top, document, foot_stance, goal, ground, vertical_wall, wall
from clamber_traversability.contact_points import clearance_score, contact_point_grids
from clamber_traversability.features import TraversabilityFeatures
from clamber_traversability.step_model import (
    core_step_model,
    foot_combinations,
    translation_tuples,
    window_moves,
)


def environment(*surfaces, obstacles=None):  # type: ignore[no-untyped-def]
    """Start and goal at the first surface's centre."""
    x, y, z = np.mean(surfaces[0]["vertices"], axis=0)
    return environment_from_document(document("t", list(surfaces), foot_stance(x, y, z), goal(x, y, z),
                                              obstacles=obstacles))


FLOOR = ground(box_top(-2.0, 2.0, -2.0, 2.0))


def test_clearance_score_is_the_eq_5_6_ramp() -> None:
    values = clearance_score(np.array([0.0, 0.0675, 0.10475, 0.142, 0.5]), 0.0675, 0.142)
    assert np.allclose(values, [0.0, 0.0, 0.5, 1.0, 1.0])


def test_clearance_is_the_distance_to_the_nearest_point_in_collision() -> None:
    # a 1 m square plate; a second plate 0.3 m above covers its half x > 0 (Fig. 5.4)
    env = environment(ground(box_top(-0.5, 0.5, -0.5, 0.5)), ground(box_top(0.0, 1.0, -0.5, 0.5, z=0.3)))
    grids = contact_point_grids(env, 0.025)
    points = np.array([[-0.25, 0.0, 0.0], [-0.4, 0.0, 0.0], [-0.1, 0.0, 0.0], [0.2, 0.0, 0.0]])
    delta = grids.lookup(env, np.zeros(4, dtype=int), points)
    assert delta[0] == pytest.approx(0.25, abs=0.026)   # 0.25 m from the left edge and from the cover
    assert delta[1] == pytest.approx(0.1, abs=0.026)
    assert delta[2] == pytest.approx(0.1, abs=0.026)    # the covered half counts as in collision
    assert delta[3] == 0.0
    top = grids.lookup(env, np.ones(1, dtype=int), np.array([[0.5, 0.0, 0.3]]))
    assert top[0] == pytest.approx(0.5, abs=0.026)      # nothing above the upper plate


def test_a_box_above_a_floor_covers_it() -> None:
    box = {"center": [0.0, 0.0, 0.3], "size": [0.4, 0.4, 0.2], "quaternion": [0.0, 0.0, 0.0, 1.0]}
    env = environment(FLOOR, obstacles=[box])
    grids = contact_point_grids(env, 0.025)
    delta = grids.lookup(env, np.zeros(2, dtype=int), np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0]]))
    assert delta[0] == 0.0 and delta[1] == pytest.approx(0.4, abs=0.026)


def test_foot_combinations_are_centred_on_the_torso() -> None:
    combos = foot_combinations(core_step_model())
    assert len(combos) == 111
    middle = combos[:, :, :2].mean(axis=1)
    assert np.allclose(middle, 0.0)
    assert np.allclose(combos[:, 0, 2] + combos[:, 1, 2], 0.0)   # mean yaw = torso heading 0 (Eq. 5.5)
    assert np.all(combos[:, 0, 1] > combos[:, 1, 1])               # the left foot on the left


def test_every_tuple_ends_in_its_direction_cell() -> None:
    resolution = 0.15
    tuples = translation_tuples(core_step_model(), resolution)
    assert np.allclose(tuples.directions, window_moves(resolution) * resolution)
    assert {tuple(v) for v in np.round(tuples.directions, 6).tolist()} == \
        {(-0.3, 0.0), (-0.15, 0.0), (0.0, -0.15), (0.0, 0.15), (0.15, 0.0), (0.3, 0.0)}
    feet = tuples.feet()
    v = tuples.directions[tuples.direction]
    after_left_moved = 0.5 * (feet[:, 1] + feet[:, 2])    # right foot stands
    after_right_moved = 0.5 * (feet[:, 0] + feet[:, 2])
    in_cell = lambda mid: np.all(np.abs(mid - v) <= resolution / 2 + 1e-9, axis=1)  # noqa: E731
    assert np.all(in_cell(after_left_moved) | in_cell(after_right_moved))
    assert np.bincount(tuples.direction).min() > 0


def test_window_moves_of_a_turned_torso_follow_the_ellipse() -> None:
    assert len(window_moves(0.15, 0.0)) == 6
    turned = window_moves(0.15, math.pi / 2)
    assert {tuple(m) for m in turned.tolist()} == {(0, 1), (0, 2), (1, 0), (-1, 0), (0, -1), (0, -2)}


def test_open_floor_scores_every_tuple_and_no_foothold_scores_nothing() -> None:
    env = environment(FLOOR)
    features = TraversabilityFeatures(env)
    windows = np.array([[0.0, 0.0, 0.0], [0.1, -0.2, math.radians(60)], [5.0, 5.0, 0.0], [2.2, 0.0, 0.0]])
    out = features.compute(windows)
    per_direction = np.bincount(features.tuples.direction)
    assert np.allclose(out.foot[0], per_direction) and np.allclose(out.foot[1], per_direction)
    assert out.combinations[:2].tolist() == [111, 111]
    assert np.all(out.foot[2:] == 0.0) and out.combinations[2:].tolist() == [0, 0]
    assert np.all(out.palm == 0.0) and not out.reach.any()


def test_a_floor_edge_ahead_lowers_the_forward_scores_only() -> None:
    env = environment(ground(box_top(-2.0, 0.3, -2.0, 2.0)))
    out = TraversabilityFeatures(env).compute(np.array([[0.0, 0.0, 0.0]]))
    directions = TraversabilityFeatures(env).directions
    forward, backward = directions[:, 0] > 0, directions[:, 0] < 0
    full = np.bincount(TraversabilityFeatures(env).tuples.direction)
    assert np.all(out.foot[0, forward] < 0.8 * full[forward])
    assert np.all(out.foot[0, directions[:, 0] > 0.2] < 0.1 * full[directions[:, 0] > 0.2])
    assert np.allclose(out.foot[0, backward], full[backward])


def test_palm_scores_fall_in_the_quadrants_of_the_wall() -> None:
    # a wall 0.7 m to the left of the origin, facing -y, spanning x in [-1, 1]
    env = environment(FLOOR, wall(vertical_wall(-1.0, 1.0, 0.7, 0.5, 2.5, -1.0)))
    features = TraversabilityFeatures(env)
    out = features.compute(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi], [0.0, -1.5, 0.0]]))
    assert out.palm[0, 0] > 0 and out.palm[0, 1] > 0 and out.palm[0, 2] == 0 and out.palm[0, 3] == 0
    assert out.reach[0].tolist() == [True, False]
    # turned round, the wall is on the right; front and back swap with it
    # (the right shoulder of the turned torso casts the left shoulder's rays; the wall is symmetric about x = 0
    # and the three lateral rays count as ahead in both poses)
    assert np.allclose(out.palm[1], [0.0, 0.0, out.palm[0, 1], out.palm[0, 0]])
    assert out.reach[1].tolist() == [False, True]
    assert np.all(out.palm[2] == 0.0) and not out.reach[2].any()   # 2.2 m away: out of reach


def test_palm_score_is_the_clearance_not_the_orientation() -> None:
    # the same wall, but only 0.1 m tall: every hit lies within r_ins = 0.07 m of an edge
    env = environment(FLOOR, wall(vertical_wall(-1.0, 1.0, 0.7, 1.4, 1.5, -1.0)))
    out = TraversabilityFeatures(env).compute(np.array([[0.0, 0.0, 0.0]]))
    assert out.reach[0, 0]                        # rays do hit it
    assert np.all(out.palm[0] == 0.0)             # but no contact point has clearance for a palm
    wide = environment(FLOOR, wall(vertical_wall(-1.0, 1.0, 0.7, 0.5, 2.5, -1.0)))
    scored = TraversabilityFeatures(wide).compute(np.array([[0.0, 0.0, 0.0]]))
    assert scored.palm[0, :2].sum() > 10.0


def test_features_of_a_window_do_not_depend_on_the_batch() -> None:
    env = environment(FLOOR, wall(vertical_wall(-1.0, 1.0, 0.7, 0.5, 2.5, -1.0)))
    rng = np.random.default_rng(3)
    windows = np.column_stack([rng.uniform(-1.5, 1.5, 30), rng.uniform(-1.5, 1.5, 30),
                               rng.choice(np.radians(np.arange(0, 360, 30)), 30)])
    features = TraversabilityFeatures(env)
    whole = features.compute(windows)
    part = features.compute(windows[::7])
    assert np.allclose(whole.foot[::7], part.foot) and np.allclose(whole.palm[::7], part.palm)
    assert np.array_equal(whole.reach[::7], part.reach)
    vectors = whole.vectors(3)
    assert vectors.shape == (30, 6, 5) and np.allclose(vectors[:, :, 0], whole.foot)
    assert whole.vectors(0).shape == (30, 6, 1) and np.allclose(whole.vectors(2)[:, 0, 1:], whole.palm[:, 2:])


def test_the_right_hand_casts_the_turned_left_hands_rays() -> None:
    # walls on both sides, the right one shorter; the twin shortcut against casting the right hand itself
    env = environment(FLOOR, wall(vertical_wall(-1.0, 1.0, 0.7, 0.5, 2.5, -1.0)),
                      wall(vertical_wall(-0.6, 1.2, -0.6, 0.9, 1.9, 1.0)))
    features = TraversabilityFeatures(env)
    rng = np.random.default_rng(5)
    windows = np.column_stack([rng.uniform(-0.8, 0.8, 25), rng.uniform(-0.3, 0.3, 25),
                               rng.choice(np.radians(np.arange(0, 360, 30)), 25)])
    _, _, height = features.foot_scores(windows)
    palm, reach = features.palm_scores(windows, height)
    right, right_reach = features._hand_scores(windows, height, 1, 0.3)
    assert np.allclose(palm[:, 2], right[:, 1]) and np.allclose(palm[:, 3], right[:, 0])
    assert np.array_equal(reach[:, 1], right_reach) and reach.all(axis=1).any()


def test_settings_from_the_robot_config() -> None:
    from clamber.model.robot import load_robot
    from clamber_traversability.features import FeatureSettings

    text = FeatureSettings()
    assert text.foot_clearance == (0.0675, 0.142) and text.palm_clearance == (0.07, 0.122)
    assert text.shoulders == ((0.0, 0.3, 1.45), (0.0, -0.3, 1.45)) and text.palm_length == (0.3, 0.65)
    talos = FeatureSettings.from_robot(load_robot("talos"))
    assert talos.foot_clearance == pytest.approx((0.06, math.hypot(0.1, 0.06)))      # 0.2 x 0.12 m soles
    assert talos.palm_clearance == pytest.approx((0.045, math.hypot(0.045, 0.05)))   # 0.09 x 0.1 m fingertips
    assert talos.shoulders[0] == pytest.approx((-0.019, 0.291, 1.37)) and talos.palm_length == (0.40, 0.79)
    # no twin shortcut for shoulders off the lateral axis: both hands are cast, and a wall still reaches
    env = environment(FLOOR, wall(vertical_wall(-1.0, 1.0, 0.7, 0.5, 2.5, -1.0)))
    out = TraversabilityFeatures(env, talos).compute(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi]]))
    assert out.reach.tolist() == [[True, False], [False, True]]
