"""The Ch. V features (Alg. 5) computed in chunks of windows equal the former one-batch computation, and a
deadline stops them between chunks (the segmented planner then ends with the start stance only)."""
from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest

from clamber.app.cli import compose
from clamber.app.compose import build_planner, finish_plan, robot_of
from clamber.interfaces import SearchLimits
from clamber.scenes import load_scene
from clamber_traversability.features import FeaturesStopped, TraversabilityFeatures
from clamber_traversability.guiding_path import TorsoGrid

#: builtin scenes with walls, and the stride through their windows (6: a cell's headings k and k + 6, twins)
SCENES = (("walk_flat_with_wall", 0, 1), ("two_corridor", 0, 6), ("two_staircase", 1, 6))


@pytest.mark.parametrize("name,seed,stride", SCENES)
def test_chunked_features_equal_the_one_batch_computation(name: str, seed: int, stride: int) -> None:
    environment = load_scene(name, seed)
    computer = TraversabilityFeatures(environment)
    windows = TorsoGrid.of(environment, 0.15, math.radians(30.0)).windows()[::stride]
    features = computer.compute(windows, chunk=700)   # no multiple of the headings kept: cuts move to a cell's first
    # the former computation: Alg. 5 on the whole batch at once
    foot, combinations, height = computer.foot_scores(windows)
    palm, reach = computer.palm_scores(windows, height)
    assert reach[:, 0].sum() > 100 and reach[:, 1].sum() > 100 and palm.max() > 1.0   # walls within reach
    assert combinations.max() == 111 and np.isnan(height).any()                     # open floor and holes
    for got, expected in zip((features.foot, features.combinations, features.palm, features.reach),
                             (foot, combinations, palm, reach)):
        assert np.array_equal(got, expected)


def test_a_passed_deadline_stops_the_features_between_chunks() -> None:
    environment = load_scene("two_corridor", 0)
    computer = TraversabilityFeatures(environment)
    windows = TorsoGrid.of(environment, 0.15, math.radians(30.0)).windows()
    with pytest.raises(FeaturesStopped, match="windows"):
        computer.compute(windows, deadline=time.monotonic())


def test_a_deadline_inside_the_features_stops_the_segmented_planner_with_the_start_only() -> None:
    cfg, registry = compose(["env=two_corridor", "seed=0", "planner=segmented", "traversability=features",
                             "planner.ra_planner=null", "plot=null", "progress=false", "time_limit=0.2"])
    environment, robot = load_scene("two_corridor", 0), robot_of(cfg)
    outcome = build_planner(cfg, registry, environment, robot).plan(SearchLimits(time_limit=0.2))
    document, report = finish_plan(outcome, cfg, registry, environment, robot)
    assert report.ok, report.summary()
    assert document["status"] == "no_plan"      # timeout only for an interrupted run (docs: segmented planner)
    done, total = (int(v) for v in re.search(r"after (\d+) of (\d+) windows' features", document["message"]).groups())
    assert done < total == len(TorsoGrid.of(environment, 0.15, math.radians(30.0)).windows())
    assert len(document["stances"]) == 1 and document["transitions"] == [] and "guiding_path" not in document
    assert document["stats"]["guiding_path"] == "stopped" and document["stats"]["segment_count"] == 0
