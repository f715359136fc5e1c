#!/usr/bin/env python
"""Benchmark of the Ch. VII capturability planner (clamber_capturability) — a script, not a test.

Measures, in one run on one machine:

(a) the capturability cost per transition (target ≤ 1 ms): the feasible
    transitions of real expansions on ``rubble_with_wall`` priced by
    ``CapturabilityCost.terms`` — all capture options and swing samples of an
    expansion in one batched model call — for Swing Phase Discretization
    (Eq. 7.4) and Worst-case CoM (Eq. 7.5), beside the distance cost of the
    same batches; and, alternating with it over ``--rounds`` in the same run,
    the per-query cost path of commit ``--baseline`` (the plugin of that commit
    from ``git archive``, in a child process, same models and expansions): the
    ratio new/old and the largest c_cap difference between the two;
(b) a rubble-with-wall plan with each estimator (target: within 60 s): the
    time of the first solution;
(c) the Monte-Carlo P_success of the distance-only baseline and the
    capturability-aware planners on rubble_with_wall over ``--seeds`` scenes
    (target ≥ 97 %; the seed 79.8 → 97.1 %), evaluated with the optimiser
    (``clamber evaluate capturability``), with ``--angular-limit`` the bounded
    verdict too.

Prints one JSON object on stdout, progress on stderr. Usage::

    .venv/bin/python benchmarks/bench_capturability.py [--models DIR] [--expansions 20] [--seeds 5]
        [--time-limit 60] [--angular-limit 20] [--rounds 3] [--baseline REV|none] [--skip-plans]
        [--skip-p-success]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: the last commit with the per-query cost path (``CaptureQueries`` of per-row stances, module forward passes)
BASELINE = "74716fd"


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


def time_cost(models: list[str], count: int) -> dict:
    """One pass of the capturability cost over ``count`` fresh expansions per estimator (capture poses
    built on the way, as in a search), beside the distance cost; the c_cap of every transition."""
    out = {}
    for estimator in ("swing", "worst_case"):
        graph, batches = expansions([*models, f"edge_cost.capturability.estimator={estimator}"], count)
        costs = {c.config.name: c for c in graph.edge_costs}
        capture, distance = costs["capturability"], costs["distance"]
        capture.terms(batches[0][:2])   # the model and the capture poses' transition model are built lazily
        calls, queries = capture.calls, capture.queries
        timings, values = {}, []
        for name, cost in (("capturability", capture), ("distance", distance)):
            started = time.perf_counter()
            for batch in batches:
                terms = cost.terms(batch)
                if name == "capturability":
                    values.append(terms["capturability"])
            timings[name] = time.perf_counter() - started
        transitions = sum(len(b) for b in batches)
        out[estimator] = {
            "expansions": len(batches), "transitions": transitions,
            "ms_per_transition": 1e3 * timings["capturability"] / transitions,
            "distance_ms_per_transition": 1e3 * timings["distance"] / transitions,
            "model_calls_per_expansion": (capture.calls - calls) / len(batches),
            "queries_per_transition": (capture.queries - queries) / transitions,
            "c_cap": np.concatenate(values).tolist(),
        }
    return out


def baseline_tree(revision: str, folder: Path) -> Path:
    """The plugin as of ``revision`` (``git archive``, no worktree): ``folder/plugins`` holds
    ``clamber_capturability`` of that commit."""
    root = Path(__file__).resolve().parent.parent
    archive = subprocess.run(["git", "-C", str(root), "archive", revision, "plugins/clamber_capturability"],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder / "plugins"


def time_baseline(plugins: Path, models: str, count: int) -> dict:
    """:func:`time_cost` in a fresh process that imports ``clamber_capturability`` from ``plugins``."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(plugins), os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run([sys.executable, __file__, "--cost-only", "--models", models, "--expansions", str(count)],
                         check=True, capture_output=True, text=True, env=env)
    result = json.loads(run.stdout)
    if not result["plugin"].startswith(str(plugins)):
        raise RuntimeError(f"baseline imported {result['plugin']}, not the tree at {plugins}")
    return result["cost"]


def bench_cost(models: str, count: int, rounds: int, baseline: str | None) -> dict:
    """The cost per transition of this tree and, alternating in the same run, of the per-query path of
    commit ``baseline``: medians over ``rounds``, the ratio new/old, and the largest c_cap difference."""
    overrides = [f"+edge_cost.capturability.model_options.models={models}"]
    runs: dict[str, list[dict]] = {"new": [], "old": []}
    with tempfile.TemporaryDirectory() as folder:
        plugins = baseline_tree(baseline, Path(folder)) if baseline else None
        for k in range(rounds):
            runs["new"].append(time_cost(overrides, count))
            if plugins is not None:
                runs["old"].append(time_baseline(plugins, models, count))
            print(f"bench_capturability: cost round {k + 1}/{rounds}: " + ", ".join(
                f"{which} {e} {r[-1][e]['ms_per_transition']:.3f}" for which, r in runs.items() if r
                for e in ("swing", "worst_case")) + " ms/transition", file=sys.stderr, flush=True)
    out = {}
    for estimator in ("swing", "worst_case"):
        new = [r[estimator] for r in runs["new"]]
        row = {key: new[0][key] for key in ("expansions", "transitions", "model_calls_per_expansion",
                                            "queries_per_transition")}
        row["ms_per_transition"] = float(np.median([r["ms_per_transition"] for r in new]))
        row["distance_ms_per_transition"] = float(np.median([r["distance_ms_per_transition"] for r in new]))
        if runs["old"]:
            old = [r[estimator] for r in runs["old"]]
            row["baseline"] = baseline
            row["baseline_ms_per_transition"] = float(np.median([r["ms_per_transition"] for r in old]))
            row["ratio_new_to_old"] = row["ms_per_transition"] / row["baseline_ms_per_transition"]
            row["baseline_queries_per_transition"] = old[0]["queries_per_transition"]
            difference = np.abs(np.array(new[0]["c_cap"]) - np.array(old[0]["c_cap"]))
            row["c_cap_max_difference"] = float(difference.max())
            row["c_cap_differing"] = int(np.count_nonzero(difference > 1e-6 * (1.0 + np.abs(old[0]["c_cap"]))))
        out[estimator] = row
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
    parser.add_argument("--rounds", type=int, default=3, help="cost timings, alternating new and baseline")
    parser.add_argument("--baseline", default=BASELINE,
                        help="commit whose per-query cost path is timed beside this tree's ('none': skip)")
    parser.add_argument("--cost-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.cost_only:   # the baseline's process (time_baseline)
        import clamber_capturability

        overrides = [f"+edge_cost.capturability.model_options.models={args.models}"]
        json.dump({"plugin": clamber_capturability.__file__, "cost": time_cost(overrides, args.expansions)},
                  sys.stdout)
        return 0
    shipped = str(Path(__file__).resolve().parent.parent / "plugins" / "clamber_capturability" / "models" / "talos")
    models = [f"+edge_cost.capturability.model_options.models={args.models}"] if args.models else []
    result = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "load": os.getloadavg()},
              "cost": bench_cost(args.models or shipped, args.expansions, args.rounds,
                                 None if args.baseline == "none" else args.baseline)}
    result["machine"]["load_after_cost"] = os.getloadavg()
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
