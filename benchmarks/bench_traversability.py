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
  ``search=dijkstra``, on the same tables);
* beside it, how long a guiding path given a deadline 0.5 s away on
  two_corridor (seed 0, ``features`` model) takes to stop (or to finish).

``--baseline REV`` times the plugin of git revision ``REV`` in the same run:
each repeat runs one measurement of this tree and one of ``REV``'s
``plugins/clamber_traversability`` (``git archive``, ``PYTHONPATH``) in fresh
processes, alternating, and prints both with the load averages.

    .venv/bin/python benchmarks/bench_traversability.py [--repeats 3] [--seed 0] [--baseline REV]
"""
from __future__ import annotations

import argparse
import io
import json
import math
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

from clamber.formats.environment import environment_from_document
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.scenes._build import box_top, deg, document, foot_stance, goal, ground, rubble_grid, rubble_wall
from clamber_traversability.features import TraversabilityFeatures
from clamber.scenes import load_scene
from clamber_traversability.guiding_path import GuidingPathPlanner, GuidingPathSettings, GuidingPathStopped, TorsoGrid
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


KEYS = ("features", "grids", "foot", "palm", "model+planner", "astar", "dijkstra", "total", "stop_0.5")
LABELS = {"features": "features (grids + Alg. 5)", "grids": "  contact-point and foot grids",
          "foot": "  foot scores S_f", "palm": "  palm scores S_p (rays)",
          "model+planner": "features + predictions + planner", "astar": "A* query",
          "dijkstra": "  search=dijkstra query", "total": "features + guiding path",
          "stop_0.5": "two_corridor, deadline 0.5 s: stops at"}


def measure(document_: dict, seed: int) -> tuple[dict[str, float], str]:
    """One run of every stage on a fresh environment object; the stage times (s) and the path's summary."""
    times: dict[str, float] = {}
    environment = environment_from_document(document_)
    windows = TorsoGrid.of(environment, 0.15, math.radians(30.0)).windows()
    began = time.perf_counter()
    computer = TraversabilityFeatures(environment)
    built = time.perf_counter()
    _, _, height = computer.foot_scores(windows)
    feet = time.perf_counter()
    computer.palm_scores(windows, height)
    done = time.perf_counter()
    times.update(features=done - began, grids=built - began, foot=feet - built, palm=done - feet)
    environment = environment_from_document(document_)
    context = PlanningContext(environment, load_robot("talos"), seed)
    began = time.perf_counter()
    model = FeatureTraversability(FeatureTraversability.Config(), context)
    planner = GuidingPathPlanner(environment, model)
    ready = time.perf_counter()
    path = planner.plan((0.5, 0.0, 0.0), (9.5, 0.0))
    done = time.perf_counter()
    times.update({"model+planner": ready - began, "astar": done - ready, "total": done - began})
    compiled = GuidingPathPlanner(environment, model, GuidingPathSettings(search="dijkstra"))
    began = time.perf_counter()
    compiled.plan((0.5, 0.0, 0.0), (9.5, 0.0))
    times["dijkstra"] = time.perf_counter() - began
    corridor = load_scene("two_corridor", 0)
    model = FeatureTraversability(FeatureTraversability.Config(), PlanningContext(corridor, load_robot("talos"), 0))
    began = time.monotonic()
    try:
        GuidingPathPlanner(corridor, model, deadline=began + 0.5)
    except GuidingPathStopped:
        pass
    times["stop_0.5"] = time.monotonic() - began
    if path is None:
        return times, "path: none"
    changes = int(np.count_nonzero(path.modes[1:] != path.modes[:-1]))
    return times, (f"path: {len(path.poses)} cells, modes {sorted(set(path.modes.tolist()))}, {changes} mode "
                   f"changes, mean dg_tr {path.traversability.mean():.3f}")


def one_run(seed: int, pythonpath: str | None) -> dict:
    """``measure`` in a fresh process (the plugin of ``pythonpath`` first on the path, if given)."""
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [pythonpath, env.get("PYTHONPATH")]))
    out = subprocess.run([sys.executable, __file__, "--seed", str(seed), "--json"], env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--baseline", default=None, help="git revision whose plugin is timed alongside")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    document_ = scene(args.seed)
    if args.json:
        times, summary = measure(document_, args.seed)
        print(json.dumps({"times": times, "summary": summary}))
        return
    runs: dict[str, list[dict]] = {"this tree": []}
    with tempfile.TemporaryDirectory() as folder:
        plugins = None
        if args.baseline:
            runs[f"baseline {args.baseline}"] = []
            root = Path(__file__).resolve().parents[1]
            archive = subprocess.run(["git", "-C", str(root), "archive", args.baseline,
                                      "plugins/clamber_traversability"], check=True, capture_output=True).stdout
            with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
                tar.extractall(folder, filter="data")
            plugins = str(Path(folder) / "plugins")
        load_before = os.getloadavg()
        for _ in range(args.repeats):
            for name in runs:
                runs[name].append(one_run(args.seed, plugins if name != "this tree" else None))
        load_after = os.getloadavg()
    best = {name: {k: min(r["times"][k] for r in rs) for k in KEYS} for name, rs in runs.items()}
    print(f"map 10 m x 6 m, {len(document_['surfaces'])} surfaces, 0.15 m x 30 deg windows; best of {args.repeats}, "
          f"alternating; load average (1, 5, 15 min) {' '.join(f'{v:.2f}' for v in load_before)} before, "
          f"{' '.join(f'{v:.2f}' for v in load_after)} after")
    names = list(runs)
    print(f"{'stage':40s}" + "".join(f"{n:>22s}" for n in names) + ("   ratio" if len(names) > 1 else ""))
    for key in KEYS:
        row = f"{LABELS[key]:40s}" + "".join(f"{best[n][key]:20.3f} s" for n in names)
        if len(names) > 1:
            row += f"   {best[names[0]][key] / best[names[1]][key]:.2f}"
        print(row)
    total = best[names[0]]["total"]
    print(f"target: features + guiding path <= {TARGET_S} s: {'met' if total <= TARGET_S else 'NOT met'} "
          f"({total:.3f} s)")
    for name in names:
        print(f"{name}: {runs[name][-1]['summary']}")


if __name__ == "__main__":
    main()
