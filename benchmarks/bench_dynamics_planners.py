#!/usr/bin/env python
"""Benchmark of the Ch. VI planners (§6.7) — a script, not a test.

``experiment=ch6_dynamic`` against ``experiment=ch6_quasistatic_baseline`` on
``steep_slope`` and ``rubble_field`` (``--seeds``); on ``wide_gap``
``ch6_dynamic_wide_gap`` against ``ch6_quasistatic_wide_gap``; for each, the
status, validation, planning time, dynamics-optimization time and the
whole-sequence objective (the quasi-static plan's contact sequence is
optimized afterwards, as in §6.7).

Prints one JSON object on stdout, progress on stderr. Usage::

    .venv/bin/python benchmarks/bench_dynamics_planners.py [--seeds 2] [--time-limit 30]
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

from clamber.robot import load_robot


def bench_planners(seeds: int, time_limit: float) -> list[dict]:
    from clamber.cli import compose, run_plan
    from clamber.compose import load_env
    from clamber.types import ActionType, Contact, Stance
    from clamber_dynamics.optimizer import OptimizerSettings
    from clamber_dynamics.sequence import sequence_problem

    robot = load_robot("talos")
    rows = []
    pairs = ("ch6_dynamic", "ch6_quasistatic_baseline")
    cases = [("steep_slope", 0, pairs, []), ("wide_gap", 0, ("ch6_dynamic_wide_gap", "ch6_quasistatic_wide_gap"), []),
             ("wide_gap", 0, ("ch6_quasistatic_wide_gap",), ["transition=contact_projection"])]
    cases += [("rubble_field", s, pairs, []) for s in range(seeds)]
    with TemporaryDirectory() as tmp:
        for scene, seed, experiments, extra in cases:
            for experiment in experiments:
                print(f"bench_dynamics: {experiment} on {scene} seed {seed}", file=sys.stderr, flush=True)
                out = Path(tmp) / "plan.json"
                cfg, registry = compose([f"experiment={experiment}", f"env={scene}", f"seed={seed}", f"out={out}",
                                         "plot=null", "progress=false", f"time_limit={time_limit}", *extra])
                started = time.perf_counter()
                code, doc = run_plan(cfg, registry)
                row = {"scene": scene, "seed": seed, "experiment": experiment, "overrides": extra,
                       "status": doc["status"],
                       "exit": code, "validation": doc["stats"].get("validation"), "balance": doc["balance"],
                       "transitions": len(doc["transitions"]), "wall_s": time.perf_counter() - started,
                       "planning_time_s": doc["stats"].get("planning_time_s"),
                       "first_solution_s": doc["solutions"][0]["time_s"] if doc["solutions"] else None,
                       "message": doc["message"]}
                if "dynamics" in doc:
                    row["dynamics_objective"] = doc["dynamics"]["objective"]
                    row["dynamics_optimization_time_s"] = doc["stats"].get("dynamics_optimization_time_s")
                    row["predicted_dynamics_cost"] = sum(t["cost"]["terms"].get("dynamics", 0.0)
                                                         for t in doc["transitions"]) / 0.1
                elif doc["status"] == "success":
                    env = load_env(scene, seed)
                    stances = [Stance({ee: Contact.from_quaternion(ee, c["position"], c["quaternion"], c["surface"])
                                       for ee, c in s["contacts"].items()}) for s in doc["stances"]]
                    actions = [(t["end_effector"], ActionType(t["type"])) for t in doc["transitions"]]
                    t0 = time.perf_counter()
                    result = sequence_problem(stances, actions, robot, OptimizerSettings(), env).solve()
                    row["dynamics_status"] = result.status
                    row["dynamics_objective"] = result.objective if result.feasible else None
                    row["dynamics_optimization_time_s"] = time.perf_counter() - t0
                rows.append(row)
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--time-limit", type=float, default=30.0)
    args = parser.parse_args()
    report: dict = {"machine": {"python": platform.python_version(), "processor": platform.processor(),
                                "machine": platform.machine()}}
    report["planners"] = bench_planners(args.seeds, args.time_limit)
    json.dump(report, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
