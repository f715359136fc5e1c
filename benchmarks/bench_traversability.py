#!/usr/bin/env python
"""Ch. V guiding path figures (issue 12 target 3): features + guiding path for a 10 m × 6 m map, target ≤ 0.5 s.

The map: 0.5 m rubble tiles (roll / pitch ±20°, §5.11) over 10 m × 6 m with a
2 m stretch of stepping stones across it and rubble walls along both long
sides (20 × 4 palm quads each). Timed, each the best of ``--repeats`` runs on a
fresh environment object (nothing cached between runs):

* features: contact-point grids, the XY foot grid, A(v) and Alg. 5 for every
  window of the 0.15 m × 30° torso grid (the foot part and the palm part apart);
* the ``features`` model's predictions for every window (one batched call, its
  features read from the same computation);
* the A* of Eqs. 5.3–5.4 from (0.5, 0, 0) to (9.5, 0) (and, beside it, the same query with
  ``search=dijkstra``, on the same tables).

    .venv/bin/python benchmarks/bench_traversability.py [--repeats 3] [--seed 0]
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from clamber.formats.environment import environment_from_document
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.scenes._build import box_top, deg, document, foot_stance, goal, ground, rubble_grid, rubble_wall
from clamber_traversability.features import TraversabilityFeatures
from clamber_traversability.guiding_path import GuidingPathPlanner, GuidingPathSettings, TorsoGrid
from clamber_traversability.models import FeatureTraversability

TARGET_S = 0.5


def scene(seed: int) -> dict:
    """The 10 m × 6 m benchmark map (x ∈ [0, 10], y ∈ [−3, 3])."""
    rng = np.random.default_rng(seed)
    surfaces = [ground(box_top(0.0, 1.0, -3.0, 3.0))]
    surfaces += rubble_grid(rng, 1.0, -3.0, 8, 12, (0.5, 0.5), max_tilt=deg(20.0))
    for x in np.arange(5.15, 7.0, 0.3):
        for y in np.arange(-2.85, 3.0, 0.3):
            surfaces.append(ground(box_top(x - 0.13, x + 0.13, y - 0.13, y + 0.13)))
    surfaces += rubble_grid(rng, 7.0, -3.0, 4, 12, (0.5, 0.5), max_tilt=deg(20.0))
    surfaces += [ground(box_top(9.0, 10.0, -3.0, 3.0))]
    surfaces += rubble_wall(rng, 0.0, 10.0, 3.1, 0.5, 2.3, -1.0, pieces=(20, 4))
    surfaces += rubble_wall(rng, 0.0, 10.0, -3.1, 0.5, 2.3, 1.0, pieces=(20, 4))
    return document("bench_10x6", surfaces, foot_stance(0.5, 0.0, 0.0), goal(9.5, 0.0, 0.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    document_ = scene(args.seed)
    keys = ("features", "grids", "foot", "palm", "model+planner", "astar", "dijkstra", "total")
    times: dict[str, list[float]] = {k: [] for k in keys}
    path = None
    for _ in range(args.repeats):
        environment = environment_from_document(document_)
        context = PlanningContext(environment, load_robot("talos"), args.seed)
        windows = TorsoGrid.of(environment, 0.15, math.radians(30.0)).windows()
        began = time.perf_counter()
        computer = TraversabilityFeatures(environment)
        built = time.perf_counter()
        _, _, height = computer.foot_scores(windows)
        feet = time.perf_counter()
        computer.palm_scores(windows, height)
        done = time.perf_counter()
        times["features"].append(done - began)
        times["foot"].append(feet - built)
        times["palm"].append(done - feet)
        times["grids"].append(built - began)
        environment = environment_from_document(document_)
        context = PlanningContext(environment, load_robot("talos"), args.seed)
        began = time.perf_counter()
        model = FeatureTraversability(FeatureTraversability.Config(), context)
        planner = GuidingPathPlanner(environment, model)
        ready = time.perf_counter()
        path = planner.plan((0.5, 0.0, 0.0), (9.5, 0.0))
        done = time.perf_counter()
        times["model+planner"].append(ready - began)
        times["astar"].append(done - ready)
        times["total"].append(done - began)
        compiled = GuidingPathPlanner(environment, model, GuidingPathSettings(search="dijkstra"))
        began = time.perf_counter()
        compiled.plan((0.5, 0.0, 0.0), (9.5, 0.0))
        times["dijkstra"].append(time.perf_counter() - began)
    best = {k: min(v) for k, v in times.items() if v}
    print(f"map 10 m x 6 m, {len(document_['surfaces'])} surfaces, {len(windows)} windows (0.15 m, 30 deg)")
    print(f"features (grids + Alg. 5)        {best['features']:.3f} s")
    print(f"  contact-point and foot grids   {best['grids']:.3f} s")
    print(f"  foot scores S_f                {best['foot']:.3f} s")
    print(f"  palm scores S_p (rays)         {best['palm']:.3f} s")
    print(f"features + predictions + planner {best['model+planner']:.3f} s")
    print(f"A* query                         {best['astar']:.3f} s   (search=dijkstra: {best['dijkstra']:.3f} s)")
    print(f"features + guiding path          {best['total']:.3f} s   (target <= {TARGET_S} s: "
          f"{'met' if best['total'] <= TARGET_S else 'NOT met'})")
    if path is not None:
        changes = int(np.count_nonzero(path.modes[1:] != path.modes[:-1]))
        print(f"path: {len(path.poses)} cells, modes {sorted(set(path.modes.tolist()))}, {changes} mode changes, "
              f"mean dg_tr {path.traversability.mean():.3f}")
    else:
        print("path: none")


if __name__ == "__main__":
    main()
