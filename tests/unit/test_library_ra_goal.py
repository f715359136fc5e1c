"""An adapted plan ends at the goal (:func:`clamber_library.adaptation.end_at_goal`).

A retrieved plan longer than the query environment's way passes through the goal and goes on; the
search's goal test (Alg. 1) would have ended it at the first stance that reaches the goal, so the
adaptation cuts it there. A plan whose last stance reaches the goal is kept whole; one that never
reaches it is not placed.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from clamber.model.types import LEFT_FOOT, RIGHT_FOOT, Contact, Stance
from clamber.scenes import load_scene

from clamber_library.adaptation import end_at_goal
from tests.unit.test_library_planners import _plan


def _stance(x: float, y: float = 0.0) -> Stance:
    return Stance({LEFT_FOOT: Contact(LEFT_FOOT, np.array([x, y + 0.1, 0.0]), np.eye(3), 0),
                   RIGHT_FOOT: Contact(RIGHT_FOOT, np.array([x, y - 0.1, 0.0]), np.eye(3), 0)})


def test_a_plan_past_the_goal_ends_at_the_first_stance_that_reaches_it() -> None:
    environment = load_scene("walk_flat_with_wall", 0)
    gx, gy = environment.goal.position[:2]
    passing = [_stance(0.0, gy), _stance(gx / 2, gy), _stance(gx, gy), _stance(gx + 0.05, gy),
               _stance(gx + 1.0, gy)]
    assert environment.reached_goal(passing[3]) and not environment.reached_goal(passing[-1])
    ended = end_at_goal(passing, environment)
    assert ended is not None and len(ended) == 3 and ended[-1] is passing[2]


def test_a_plan_ending_at_the_goal_is_kept_whole_and_one_missing_it_is_not_placed() -> None:
    environment = load_scene("walk_flat_with_wall", 0)
    gx, gy = environment.goal.position[:2]
    through = [_stance(0.0, gy), _stance(gx, gy), _stance(gx + 0.05, gy)]   # reaches it twice, ends in it
    assert end_at_goal(through, environment) is through
    short = [_stance(0.0, gy), _stance(gx / 3, gy), _stance(gx / 2, gy)]
    assert end_at_goal(short, environment) is None
    assert end_at_goal([_stance(gx, gy)], environment) is not None   # the start stance alone at the goal


def test_ra_finds_a_library_plan_cut_at_a_nearer_goal(tmp_path: Path) -> None:
    library = tmp_path / "twenty.sqlite"
    shutil.copyfile(Path(__file__).parent / "data" / "library_20_quasistatic.sqlite", library)
    environment = load_scene("walk_flat_with_wall", 0)   # goal 1.2 m ahead: the 20 plans walk 2-4 m
    plan, outcome = _plan(["experiment=ch4_library", "planner=ra", "planner.motion=''", "planner.deepening=0",
                           f"plan_library.path={library}"], environment)
    assert outcome.status == "success" and plan["stats"]["validation"] == "passed"
    assert outcome.stats["adaptation"]["stances_cut"] >= 1
    assert environment.reached_goal(outcome.stances[-1])
    assert not any(environment.reached_goal(s) for s in outcome.stances[:-1])
