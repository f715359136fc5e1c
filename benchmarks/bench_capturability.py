#!/usr/bin/env python
"""Benchmark of the Ch. VII capturability planner (clamber_capturability) — a script, not a test.

Measures, in one run on one machine:

(a) the capturability cost per transition (target ≤ 1 ms): the feasible
    transitions of real expansions on ``rubble_with_wall`` priced by
    ``CapturabilityCost.terms`` — all capture options and swing samples of an
    expansion in one batched model call — for Swing Phase Discretization
    (Eq. 7.4) and Worst-case CoM (Eq. 7.5), beside the distance cost of the
    same batches (the baseline measured in the same run);
(b) a rubble-with-wall plan with each estimator (target: within 60 s): the
    time of the first solution;
(c) the Monte-Carlo P_success of the distance-only baseline and the
    capturability-aware planners on rubble_with_wall over ``--seeds`` scenes
    (target ≥ 97 %; the seed 79.8 → 97.1 %), evaluated with the optimiser
    (``clamber evaluate capturability``), with ``--angular-limit`` the bounded
    verdict too.

Prints one JSON object on stdout, progress on stderr. Usage::

    .venv/bin/python benchmarks/bench_capturability.py [--models DIR] [--expansions 20] [--seeds 5]
        [--time-limit 60] [--angular-limit 20] [--skip-plans] [--skip-p-success]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def expansions(overrides: list[str], count: int):  # type: ignore[no-untyped-def]
    """The planner graph of ``overrides`` on rubble_with_wall and the feasible batches of ``count`` expansions
    (breadth first from the start)."""
    from clamber.app.cli import compose
    from clamber.app.compose import build_planner, load_env, robot_of

    cfg, registry = compose(["experiment=ch7_capturability", "env=rubble_with_wall", *overrides])
    environment = load_env("rubble_with_wall", 0)
    planner = build_planner(cfg, registry, environment, robot_of(cfg))
    graph = planner.graph
    frontier, batches = [graph.start], []
    while frontier and len(batches) < count:
        state = frontier.pop(0)
        batch = graph.feasible(graph.transitions.candidates(state))
        if batch:
            batches.append(batch)
            frontier.extend(t.child for t in batch[:: max(1, len(batch) // 3)])
    return graph, batches


def bench_cost(models: list[str], count: int) -> dict:
    out = {}
    for estimator in ("swing", "worst_case"):
        graph, batches = expansions([*models, f"edge_cost.capturability.estimator={estimator}"], count)
        costs = {c.config.name: c for c in graph.edge_costs}
        capture, distance = costs["capturability"], costs["distance"]
        capture.terms(batches[0][:2])   # the model and the capture poses' transition model are built lazily
        calls, queries = capture.calls, capture.queries
        timings = {}
        for name, cost in (("capturability", capture), ("distance", distance)):
            started = time.perf_counter()
            for batch in batches:
                cost.terms(batch)
            timings[name] = time.perf_counter() - started
        transitions = sum(len(b) for b in batches)
        out[estimator] = {
            "expansions": len(batches), "transitions": transitions,
            "ms_per_transition": 1e3 * timings["capturability"] / transitions,
            "distance_ms_per_transition": 1e3 * timings["distance"] / transitions,
            "ratio_to_distance": timings["capturability"] / timings["distance"],
            "model_calls_per_expansion": (capture.calls - calls) / len(batches),
            "queries_per_transition": (capture.queries - queries) / transitions,
        }
        print(f"bench_capturability: cost {estimator}: {out[estimator]['ms_per_transition']:.3f} ms/transition",
              file=sys.stderr, flush=True)
    return out


def bench_plans(models: list[str], time_limit: float) -> dict:
    from clamber.app.cli import compose, run_plan

    out = {}
    with tempfile.TemporaryDirectory() as folder:
        for approach, edge in (("baseline", "[distance_ch6]"), ("swing", "[distance_ch6,capturability_ch7]"),
                               ("worst_case", "[distance_ch6,capturability_worst_case]")):
            extra = models if approach != "baseline" else []
            cfg, registry = compose(["experiment=ch7_capturability", "env=rubble_with_wall", f"edge_cost={edge}",
                                     f"time_limit={time_limit}", "progress=false", f"out={folder}/p.json",
                                     "plot=null", *extra])
            status, document = run_plan(cfg, registry, quiet=True)
            solutions = document["solutions"]
            out[approach] = {"status": document["status"], "validation": document["stats"]["validation"],
                             "first_solution_s": solutions[0]["time_s"] if solutions else None,
                             "best_solution_s": solutions[-1]["time_s"] if solutions else None,
                             "expansions": document["stats"]["expansions"], "steps": len(document["transitions"]),
                             "predicted_p_success": document["stats"].get("capturability", {}).get("p_success")}
            print(f"bench_capturability: plan {approach}: {out[approach]}", file=sys.stderr, flush=True)
    return out


def bench_p_success(models: str | None, seeds: int, time_limit: float, angular_limit: float | None,
                    capture_poses: int | None) -> dict:
    from clamber_capturability.experiment import run, table

    with tempfile.TemporaryDirectory() as folder:
        rows = run(["rubble_with_wall"], seeds, ["baseline", "swing", "worst_case"], time_limit, 10000,
                   capture_poses, models, Path(folder), angular_limit)
    summary = {}
    for approach in ("baseline", "swing", "worst_case"):
        done = [r for r in rows if r["approach"] == approach and "p_success" in r]
        summary[approach] = {
            "plans": len(done), "p_success_mean": float(np.mean([r["p_success"] for r in done])) if done else None,
            "failed_pairs_mean": float(np.mean([r["failed"] for r in done])) if done else None}
        if done and "bounded" in done[0]:
            summary[approach]["bounded_p_success_mean"] = float(np.mean([r["bounded"]["p_success"] for r in done]))
            summary[approach]["bounded_failed_pairs_mean"] = float(np.mean([r["bounded"]["failed"] for r in done]))
    return {"rows": rows, "summary": summary, "table": table(rows)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--models", default=None, help="capturability model folder (default: shipped)")
    parser.add_argument("--expansions", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--angular-limit", type=float, default=None)
    parser.add_argument("--capture-poses", type=int, default=None)
    parser.add_argument("--skip-plans", action="store_true")
    parser.add_argument("--skip-p-success", action="store_true")
    args = parser.parse_args()
    models = [f"+edge_cost.capturability.model_options.models={args.models}"] if args.models else []
    result = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                          "load": os.getloadavg()}, "cost": bench_cost(models, args.expansions)}
    if not args.skip_plans:
        result["plans"] = bench_plans(models, args.time_limit)
    if not args.skip_p_success:
        result["p_success"] = bench_p_success(args.models, args.seeds, args.time_limit, args.angular_limit,
                                              args.capture_poses)
    json.dump(result, sys.stdout, indent=1, default=float)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
