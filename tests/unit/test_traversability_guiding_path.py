"""The guiding torso path over SE(2) × M (Ch. V §5.4, Eqs. 5.3–5.4) with the untrained ``features`` model."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.formats.environment import environment_from_document
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.scenes._build import box_top, document, foot_stance, goal, ground, vertical_wall, wall
from clamber_traversability.guiding_path import GuidingPathPlanner, GuidingPathSettings, TorsoGrid
from clamber_traversability.models import FeatureTraversability
from clamber_traversability.segmenter import Eq59Segmenter

PASSAGE = (2.5, 4.5)   # x range of the stepping stones beside the wall


def corridor(with_wall: bool) -> PlanningContext:
    """Floor, 2 m of 0.28 m stepping stones (two rows), floor; a wall on the left of the stones only."""
    surfaces = [ground(box_top(-0.5, 2.5, -0.8, 0.8)), ground(box_top(4.5, 7.5, -0.8, 0.8))]
    for x in np.arange(PASSAGE[0] + 0.15, PASSAGE[1], 0.3):
        for y in (-0.13, 0.13):
            surfaces.append(ground(box_top(x - 0.14, x + 0.14, y - 0.14, y + 0.14)))
    if with_wall:
        surfaces.append(wall(vertical_wall(PASSAGE[0], PASSAGE[1], 0.75, 0.6, 2.2, -1.0)))
    scene = document("palm_passage", surfaces, foot_stance(), goal(7.0, 0.0, 0.0))
    return PlanningContext(environment_from_document(scene), load_robot("talos"), 0)


def plan(context: PlanningContext, **settings):  # type: ignore[no-untyped-def]
    model = FeatureTraversability(FeatureTraversability.Config(), context)
    planner = GuidingPathPlanner(context.environment, model, GuidingPathSettings(**settings))
    return planner, planner.plan((0.0, 0.0, 0.0), (7.0, 0.0))


@pytest.fixture(scope="module")
def with_wall():  # type: ignore[no-untyped-def]
    return plan(corridor(True))


@pytest.fixture(scope="module")
def without_wall():  # type: ignore[no-untyped-def]
    return plan(corridor(False))


def test_the_path_switches_to_the_left_palm_in_the_passage_and_nowhere_else(with_wall) -> None:  # type: ignore
    _, path = with_wall
    assert path is not None
    assert np.allclose(path.poses[0], [0.0, 0.0, 0.0]) and np.allclose(path.poses[-1][:2], [7.05, 0.0], atol=0.08)
    changes = np.flatnonzero(path.modes[1:] != path.modes[:-1]) + 1
    assert len(changes) == 2, f"two mode changes (into and out of the passage), got modes {path.modes.tolist()}"
    assert set(path.modes.tolist()) == {0, 1}                    # feet and feet + left palm only
    palm = np.flatnonzero(path.modes == 1)
    assert np.array_equal(palm, np.arange(changes[0], changes[1]))
    starts, ends = path.poses[palm, 0], path.poses[palm + 1, 0]
    # the palm mode only within palm reach of the wall (shoulder 0.3 m + 0.65 m rays)
    assert starts.min() >= PASSAGE[0] - 0.7 and ends.max() <= PASSAGE[1] + 0.7
    # and over the whole stepping-stone stretch
    crossing = (path.poses[:-1, 0] >= PASSAGE[0] + 0.2) & (path.poses[:-1, 0] <= PASSAGE[1] - 0.2)
    assert crossing.any() and np.all(path.modes[crossing] == 1)


def test_without_the_wall_the_path_keeps_to_the_feet(with_wall, without_wall) -> None:  # type: ignore[no-untyped-def]
    _, path = without_wall
    assert path is not None and np.all(path.modes == 0)
    # the stones are hard for the feet alone: the Δg_tr there is far above the walled path's
    _, walled = with_wall
    on_stones = lambda p: (p.poses[:-1, 0] > PASSAGE[0] + 0.2) & (p.poses[:-1, 0] < PASSAGE[1] - 0.2)  # noqa: E731
    assert path.traversability[on_stones(path)].mean() > 3 * walled.traversability[on_stones(walled)].mean()


def test_edges_follow_the_torso_window_and_turn_by_one_bin_at_most(with_wall) -> None:  # type: ignore[no-untyped-def]
    planner, path = with_wall
    steps = np.diff(path.poses, axis=0)
    turn = np.abs((steps[:, 2] + math.pi) % (2 * math.pi) - math.pi)
    assert np.all(turn <= math.radians(30) + 1e-9)
    c, s = np.cos(path.poses[:-1, 2]), np.sin(path.poses[:-1, 2])
    ahead = c * steps[:, 0] + s * steps[:, 1]
    across = -s * steps[:, 0] + c * steps[:, 1]
    assert np.all((ahead / 0.35) ** 2 + (across / 0.15) ** 2 <= 1.0 + 1e-9)   # inside the torso window
    assert np.all(np.hypot(steps[:, 0], steps[:, 1]) > 0)                      # no turning in place
    assert np.all((path.traversability > 0.0) & (path.traversability <= 1.0))


def test_the_eq_5_3_cost_beats_the_feet_only_path(with_wall, without_wall) -> None:  # type: ignore[no-untyped-def]
    planner, path = with_wall
    settings = planner.settings
    cost = path_cost(path, settings)
    # the feet-only path of the wall-less corridor is a path here too, at the same cost (feet-only Δg_tr
    # does not see the wall): the optimum must be cheaper
    _, feet_only = without_wall
    assert np.all(feet_only.modes == 0)
    assert cost < path_cost(feet_only, settings)


def test_the_path_segments_at_its_mode_changes(with_wall) -> None:  # type: ignore[no-untyped-def]
    _, path = with_wall
    segments = Eq59Segmenter(Eq59Segmenter.Config(), corridor(True)).segment(path)
    assert [s.mode for s in segments][:1] == [0] and 1 in [s.mode for s in segments]
    changes = set((np.flatnonzero(path.modes[1:] != path.modes[:-1]) + 1).tolist())
    assert changes <= {s.start for s in segments}


def test_the_torso_grid_covers_the_foot_surfaces() -> None:
    grid = TorsoGrid.of(corridor(True).environment, 0.15, math.radians(30))
    assert np.allclose(grid.lower, [-0.6, -0.9]) and grid.shape == (55, 12) and len(grid.headings) == 12
    assert grid.cell(7.0, 0.0, math.radians(-30)) == (51, 6, 11)


def path_cost(path, settings: GuidingPathSettings) -> float:  # type: ignore[no-untyped-def]
    length = np.hypot(*np.diff(path.poses[:, :2], axis=0).T)
    return float((length + settings.w_s + settings.w_tr * path.traversability).sum()
                 + settings.w_m * np.count_nonzero(path.modes[1:] != path.modes[:-1]))


def test_astar_and_the_compiled_dijkstra_find_the_same_optimum(with_wall) -> None:  # type: ignore[no-untyped-def]
    planner, path = with_wall
    other, by_dijkstra = plan(corridor(True), search="dijkstra")
    assert by_dijkstra is not None
    assert path_cost(by_dijkstra, other.settings) == pytest.approx(path_cost(path, planner.settings), rel=1e-9)
    assert np.count_nonzero(by_dijkstra.modes[1:] != by_dijkstra.modes[:-1]) == 2
