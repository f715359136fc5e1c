#!/usr/bin/env python
"""Benchmark of clamber_library (Ch. IV, Fig. 4.6 at this machine's scale) — a script, not a test.

On the reserved test environments (``random_surfaces`` seeds from
:data:`clamber_library.datagen.TEST_SEEDS`, disjoint from the library's), one
run plans each environment with:

- ``pfs``: PFS alone (``experiment=ch4_library planner=pfs``: the ch4_random_surfaces strategies with
  the experiment's feasibility pipeline, quasi-static and kinematics); with ``--motion``, its first plan
  then goes through the motion generator (built through the registry as RA builds it, on the same
  deadline): a plan it refuses is an optimisation failure, as in the seed's Fig. 4.6;
- ``ra20``, ``ra100``, ``ra200``: RA alone on the first 20, 100, 200 plans of the shipped library
  (``planner=ra plan_library.path=<out>/library_N.sqlite``, made at the start by
  :func:`clamber_library.datagen.library_subset`);
- ``race``: PFS ∥ RA with the 200-plan library (``planner=pfs_ra planner.grow=false``: the library does
  not change during the benchmark, so every environment sees the same one).

Each plan is composed as ``clamber plan experiment=ch4_library ...`` would compose it, run in this
process (the race forks its RA child), written as a plan document and checked by the independent
validator. Per planner: found / timeout / library exhausted / optimisation failure (PFS's plan refused
by the motion generator: PFS alone, or the race's PFS side when RA found nothing either) / no plan /
invalid, RA's candidates refused by the motion generator, time to the first valid plan (the wall time
from building the planner to its return, the motion included: both PFS's weighted A* and RA stop at
their first plan);
success-vs-time and cost-vs-time plots. The targets of issue 11: the race solves >= 95 % and more
than PFS alone; RA(200)'s median time to its first valid plan <= 1/5 of PFS's on the environments
both solve.

Usage (the issue's full measurement: 30 environments at 60 s; the smaller run reported when time is short)::

    .venv/bin/python benchmarks/bench_library.py --environments 30 --time-limit 60 --out bench-library
    .venv/bin/python benchmarks/bench_library.py --environments 10 --time-limit 30 --motion ces
    .venv/bin/python benchmarks/bench_library.py --feasibility quasistatic    # the quasi-static pipeline alone

Writes ``<out>/results.json``, ``results.md``, ``success.png``, ``cost.png``; progress on stderr.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

SIZES = (20, 100, 200)
#: the outcomes of a run (:func:`category`), the table's columns
OUTCOMES = ("found", "timeout", "exhausted", "optimisation_failure", "no_plan", "invalid")


def planners(folder: Path) -> dict[str, list[str]]:
    """The overrides of each planner; RA(N) and the race use ``<folder>/library_N.sqlite``."""
    out = {"pfs": ["planner=pfs"]}
    out.update({f"ra{n}": ["planner=ra", f"plan_library.path={folder / f'library_{n}.sqlite'}"] for n in SIZES})
    out["race"] = ["planner=pfs_ra", "planner.grow=false", f"plan_library.path={folder / 'library_200.sqlite'}"]
    return out


def make_libraries(source: str, folder: Path) -> dict[int, int]:
    """``library_N.sqlite``: the first N plans of ``source`` (the shipped library when empty), N in :data:`SIZES`."""
    from clamber_library.datagen import library_subset
    from clamber_library.library import shipped_library

    sizes = {}
    for n in SIZES:
        path = folder / f"library_{n}.sqlite"
        path.unlink(missing_ok=True)
        sizes[n] = library_subset(source or shipped_library("talos"), path, n)
    return sizes


def plan_once(overrides: list[str], motion: str = "", registry: Any = None) -> dict[str, Any]:
    """Compose, build, plan, document and validate one run; its benchmark record.

    ``motion``: a motion generator for a planner without one of its own (PFS alone: ``planner`` has no
    ``motion`` option), applied to its plan after the search on the run's deadline; a refused plan is an
    optimisation failure. RA and the race take theirs as ``planner.motion=``. ``registry``: the plugin
    registry to compose with (default: the installed plugins').
    """
    from omegaconf import OmegaConf

    from clamber.app.cli import compose
    from clamber.app.compose import build_planner, load_env, robot_of
    from clamber.formats.plan import plan_document
    from clamber.interfaces import SearchLimits
    from clamber.validate import validate_plan

    from clamber_library.race import motion_verdict

    cfg, registry = compose(overrides, registry=registry)
    environment, robot = load_env(str(cfg.env), int(cfg.seed)), robot_of(cfg)
    started = time.monotonic()
    planner = build_planner(cfg, registry, environment, robot)
    own_motion = motion and "motion" not in cfg.planner
    generator = registry.build("motion_generator", {"name": motion}, planner.context) if own_motion else None
    outcome = planner.plan(SearchLimits(time_limit=float(cfg.time_limit), started=started))
    verdict = None
    if generator is not None and outcome.status == "success":
        began = time.monotonic()
        trajectory = generator.generate(outcome.stances, [step.transition.action for step in outcome.steps],
                                        deadline=started + float(cfg.time_limit))
        verdict = {"generator": motion, **motion_verdict(trajectory, time.monotonic() - began)}
    wall = time.monotonic() - started
    document = plan_document(outcome, environment, robot, OmegaConf.to_container(cfg, resolve=True))
    report = validate_plan(document, environment, robot)
    stats = outcome.stats
    race = stats.get("race") or {}
    ra_stats = stats if stats.get("library_size") is not None else race.get("ra") or {}
    if verdict is None:
        verdict = race.get("pfs_motion") if "race" in stats else stats.get("motion")
    moved = verdict is None or generator is None or verdict["status"] == "ok"
    return {"status": outcome.status, "valid": outcome.status == "success" and report.ok and moved,
            "validation": "passed" if report.ok else report.summary().splitlines()[:3], "motion": verdict,
            "time_s": wall, "cost": outcome.solutions[-1]["cost"] if outcome.solutions else None,
            "winner": stats.get("winner"), "end_reason": stats.get("end_reason"),
            "tried": ra_stats.get("tried"), "candidates": ra_stats.get("candidates"),
            "optimisation_failures": ra_stats.get("optimisation_failures", 0),
            "failures": ra_stats.get("failures"), "retrieval_time_s": ra_stats.get("retrieval_time_s"),
            "library_added": stats.get("library_added"), "message": outcome.message}


def category(record: dict[str, Any]) -> str:
    """Fig. 4.6's outcome of one run: found / timeout (PFS's search, or the run, out of time) / exhausted /
    optimisation_failure (a PFS plan the motion generator refused; the race's when RA found nothing either)
    / no_plan / invalid."""
    if record["valid"]:
        return "found"
    motion = record.get("motion") or {}
    refused = record["winner"] is None and motion.get("status") == "failed"
    if record["status"] == "success":
        if motion.get("status") == "stopped":
            return "timeout"
        return "optimisation_failure" if refused else "invalid"
    if record["status"] == "no_plan" and refused:
        return "optimisation_failure"
    if record["status"] == "no_plan" and record.get("end_reason") == "time_limit":   # PFS: no plan in time
        return "timeout"
    return {"timeout": "timeout", "library_exhausted": "exhausted"}.get(record["status"], record["status"])


def summary(records: dict[str, dict[int, dict[str, Any]]], seeds: list[int]) -> dict[str, Any]:
    """Per planner: counts of each outcome, success rate, median time; and the issue's targets."""
    out: dict[str, Any] = {}
    for name, runs in records.items():
        kinds = [category(runs[s]) for s in seeds if s in runs]
        times = [runs[s]["time_s"] for s in seeds if s in runs and runs[s]["valid"]]
        out[name] = {"runs": len(kinds), **{kind: kinds.count(kind) for kind in OUTCOMES},
                     "optimisation_failures": sum(runs[s]["optimisation_failures"] or 0 for s in seeds if s in runs),
                     "success": kinds.count("found") / max(1, len(kinds)),
                     "median_time_s": statistics.median(times) if times else None}
    targets: dict[str, Any] = {}
    if "race" in out and "pfs" in out:
        targets["race_success"] = out["race"]["success"]
        targets["race_ge_95"] = out["race"]["success"] >= 0.95
        targets["race_gt_pfs"] = out["race"]["found"] > out["pfs"]["found"]
    ra = next((n for n in ("ra200", "ra100", "ra20") if n in records), None)
    if ra and "pfs" in records:
        both = [s for s in seeds if records[ra].get(s, {}).get("valid") and records["pfs"].get(s, {}).get("valid")]
        if both:
            ra_median = statistics.median(records[ra][s]["time_s"] for s in both)
            pfs_median = statistics.median(records["pfs"][s]["time_s"] for s in both)
            targets.update({f"{ra}_vs_pfs_environments": len(both), f"{ra}_median_s": ra_median,
                            "pfs_median_s": pfs_median, "ratio": ra_median / pfs_median,
                            "ratio_le_0.2": ra_median <= pfs_median / 5.0})
    out["targets"] = targets
    return out


def plots(records: dict[str, dict[int, dict[str, Any]]], seeds: list[int], time_limit: float, out: Path) -> None:
    """Success against time and median cost of the plans found against time (Fig. 4.6 style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    grid = np.linspace(0.0, time_limit, 200)
    figures = {"success": plt.subplots(figsize=(6, 4)), "cost": plt.subplots(figsize=(6, 4))}
    for name, runs in records.items():
        found = [(runs[s]["time_s"], runs[s]["cost"]) for s in seeds if s in runs and runs[s]["valid"]]
        figures["success"][1].plot(grid, [sum(t <= g for t, _ in found) / len(seeds) for g in grid], label=name)
        costs = [statistics.median([c for t, c in found if t <= g]) if any(t <= g for t, _ in found) else math.nan
                 for g in grid]
        figures["cost"][1].plot(grid, costs, label=name)
    for key, (figure, axes) in figures.items():
        axes.set_xlabel("time (s)")
        axes.set_ylabel("success rate" if key == "success" else "median cost of the plans found")
        axes.set_title(f"random_surfaces, {len(seeds)} test environments")
        axes.grid(alpha=0.3)
        axes.legend()
        figure.tight_layout()
        figure.savefig(out / f"{key}.png", dpi=120)
        plt.close(figure)


def markdown(result: dict[str, Any]) -> str:
    rows = ["| planner | found | timeout | library exhausted | optimisation failure | no plan | invalid "
            "| RA candidates refused by the motion | median time to first valid plan (s) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for name, s in result["summary"].items():
        if name == "targets":
            continue
        median = f"{s['median_time_s']:.2f}" if s["median_time_s"] is not None else "-"
        rows.append(f"| {name} | {s['found']}/{s['runs']} | {s['timeout']} | {s['exhausted']} | "
                    f"{s['optimisation_failure']} | {s['no_plan']} | {s['invalid']} | {s['optimisation_failures']} "
                    f"| {median} |")
    return "\n".join(rows) + "\n\ntargets: " + json.dumps(result["summary"]["targets"]) + "\n"


def merge(folders: list[Path], out: Path) -> int:
    """One table and one pair of plots from runs over disjoint seeds (same planners and time limit)."""
    parts = [json.loads((folder / "results.json").read_text()) for folder in folders]
    own = ("skip", "environments", "out", "merge")   # what may differ between the parts
    settings = [{k: v for k, v in part["options"].items() if k not in own} for part in parts]
    seeds = [seed for part in parts for seed in part["seeds"]]
    if any(setting != settings[0] for setting in settings) or len(set(seeds)) != len(seeds):
        raise SystemExit("bench_library: --merge needs runs with the same options (planners, time limit, motion, "
                         "feasibility, library) over disjoint seeds")
    limits = {settings[0]["time_limit"]}
    records: dict[str, dict[int, dict[str, Any]]] = {}
    for part in parts:
        for name, runs in part["records"].items():
            records.setdefault(name, {}).update({int(s): r for s, r in runs.items()})
    result = {"machine": [part["machine"] for part in parts], "options": [part["options"] for part in parts],
              "libraries": parts[0]["libraries"], "seeds": seeds,
              "elapsed_s": [part["elapsed_s"] for part in parts], "merged": [str(f) for f in folders],
              "summary": summary(records, seeds),
              "records": {n: {str(s): r for s, r in runs.items()} for n, runs in records.items()}}
    (out / "results.json").write_text(json.dumps(result, indent=1, default=str) + "\n")
    (out / "results.md").write_text(markdown(result))
    plots(records, seeds, limits.pop(), out)
    print(markdown(result))
    return 0


def main() -> int:
    from clamber_library.datagen import TEST_SEEDS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--environments", type=int, default=30)
    parser.add_argument("--skip", type=int, default=0, help="start at this index of the test seeds")
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--planners", default="pfs,ra20,ra100,ra200,race")
    parser.add_argument("--libraries-only", action="store_true", help="make <out>/library_N.sqlite and stop")
    parser.add_argument("--motion", default="", help="the motion generator of every planner (ces; empty: none)")
    parser.add_argument("--feasibility", default="", help="feasibility checkers, comma-separated "
                        "(default: the experiment's, quasistatic,kinematics)")
    parser.add_argument("--library", default="", help="the library the subsets are taken from (default: shipped)")
    parser.add_argument("--out", default="bench-library")
    parser.add_argument("--merge", nargs="+", default=[], metavar="DIR",
                        help="plan nothing: merge the results.json of these output folders (runs over disjoint "
                             "seeds, e.g. --skip 0 and --skip 15 run side by side) into --out")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.merge:
        return merge([Path(folder) for folder in args.merge], out)
    sizes = make_libraries(args.library, out)
    print(f"bench_library: libraries {sizes} in {out}", file=sys.stderr)
    if args.libraries_only:
        return 0
    overrides = planners(out)
    seeds = list(TEST_SEEDS)[args.skip:args.skip + args.environments]
    names = args.planners.split(",")
    records: dict[str, dict[int, dict[str, Any]]] = {name: {} for name in names}
    common = ["experiment=ch4_library", f"time_limit={args.time_limit}", "plot=null", "progress=false",
              *([f"feasibility=[{args.feasibility}]"] if args.feasibility else [])]
    started = time.monotonic()
    for seed in seeds:
        for name in names:
            extra = [f"planner.motion='{args.motion}'"] if name != "pfs" else []
            record = plan_once([*common, f"seed={seed}", *overrides[name], *extra], motion=args.motion)
            records[name][seed] = record
            print(f"bench_library: seed {seed} {name:6s} {category(record):9s} {record['time_s']:6.2f} s"
                  + (f" winner {record['winner']}" if record["winner"] else "")
                  + (f" tried {record['tried']}/{record['candidates']}" if record["tried"] is not None else ""),
                  file=sys.stderr, flush=True)
        result = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                              "load_average": os.getloadavg()},
                  "options": vars(args), "libraries": sizes, "seeds": seeds, "elapsed_s": time.monotonic() - started,
                  "summary": summary(records, [s for s in seeds if s in records[names[0]]]),
                  "records": {n: {str(s): r for s, r in runs.items()} for n, runs in records.items()}}
        (out / "results.json").write_text(json.dumps(result, indent=1, default=str) + "\n")
        (out / "results.md").write_text(markdown(result))
    plots(records, seeds, args.time_limit, out)
    print(markdown(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
