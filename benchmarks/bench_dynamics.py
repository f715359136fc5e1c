#!/usr/bin/env python
"""Benchmark of clamber_dynamics (Ch. VI) — a script, not a test.

Measures, in one run on one machine:

(a) the centroidal optimizer (§6.3) per contact transition: wall time per
    solve by category, on random training-style transitions (the
    dissertation: "in the order of 100 ms" with Ipopt);
(b) the learned model per edge: the successors of real planner expansions
    (the default transition model on ``rubble_corridor``) predicted in one
    batch per expansion — the whole ``LearnedDynamics.predict`` call:
    encoding, networks, outputs back to the world frame — µs per edge (the
    dissertation: about 0.1 ms per query), and the ratio to (a). Beside it, in
    the same run, the same call of ``clamber_dynamics`` as of ``--baseline``
    (``git archive``, a child process per round, rounds alternating): the
    ratio new/old of wall and CPU time per edge, and the largest difference
    between the two revisions' predictions on every edge. Also, for both, the
    CPU time per edge when ``--group`` expansions go in one call (several
    parents per batch: what batching across expansions would give).

The planners of §6.7 are compared in ``benchmarks/bench_dynamics_planners.py``.

Prints one JSON object on stdout, progress on stderr. Usage::

    .venv/bin/python benchmarks/bench_dynamics.py [--transitions 200] [--expansions 200] [--network-only] [--baseline REV]
                                             [--rounds 4] [--passes 3] [--group 8]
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
from collections import defaultdict
from pathlib import Path

import numpy as np

from clamber.model.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
#: the commit before issue 10's batched-predict work of this checkout (the fused float32 pass of that time)
BASELINE = "0a4a40f"


def bench_optimizer(n: int, seed: int) -> dict:
    from clamber_dynamics.categories import category_of
    from clamber.physics.centroidal import OptimizerSettings, nominal_com
    from clamber_dynamics.sampling import SamplerSettings, candidate_transitions, random_environment
    from clamber_dynamics.sequence import transition_problem

    robot, settings, sampler = load_robot("talos"), OptimizerSettings(), SamplerSettings()
    rng = np.random.default_rng(seed)
    times: dict[int, list[float]] = defaultdict(list)
    feasible = 0
    while sum(len(v) for v in times.values()) < n:
        env = random_environment(rng, sampler)
        stance = env.start
        for _ in range(10):
            candidates = candidate_transitions(rng, env, robot, stance, None, sampler)
            if not candidates:
                break
            ee, kind, child = candidates[int(rng.integers(len(candidates)))]
            started = time.perf_counter()
            result = transition_problem(stance, child, ee, kind, robot, nominal_com(stance, robot), np.zeros(3),
                                        settings, env).solve()
            times[category_of(stance, ee, kind)].append(time.perf_counter() - started)
            feasible += int(result.feasible)
            if result.feasible:
                stance = child
    every = np.concatenate([np.array(v) for v in times.values()])
    return {"solves": int(len(every)), "feasible": feasible,
            "ms_per_transition_median": 1000 * float(np.median(every)),
            "ms_per_transition_mean": 1000 * float(np.mean(every)),
            "ms_by_category": {str(c): 1000 * float(np.mean(v)) for c, v in sorted(times.items())}}


def expansion_batches(expansions: int, seed: int) -> list:
    """The successors of ``expansions`` real planner expansions (default transition model, ``rubble_corridor``)."""
    from clamber.builtin.transition import ContactProjection
    from clamber.interfaces import PlanningContext
    from clamber.model.types import State
    from clamber.scenes import load_scene

    context = PlanningContext(load_scene("rubble_corridor", seed), load_robot("talos"), seed)
    model = ContactProjection(ContactProjection.Config(), context)
    rng = np.random.default_rng(seed)
    batches: list = []
    state = State(context.environment.start)
    while len(batches) < expansions:
        candidates = model.candidates(state)
        if not candidates:
            state = State(context.environment.start)
            continue
        batches.append(candidates)
        state = candidates[int(rng.integers(len(candidates)))].child
        if rng.random() < 0.1:
            state = State(context.environment.start)
    return batches


def time_predict(expansions: int, seed: int, passes: int, dump: str | None, group: int) -> dict:
    """``LearnedDynamics.predict`` of this process's ``clamber_dynamics``, once per expansion batch.

    After a warm-up (model loading, torch initialisation), ``passes`` timed
    passes over the same batches: wall time and this thread's CPU time per
    pass. ``dump`` (an ``.npz`` path) receives every prediction of the last
    pass, for the comparison of two revisions. Then as many passes with the
    successors of ``group`` consecutive expansions in one call (several
    parents per batch: what batching across expansions would give).
    """
    import clamber_dynamics
    from clamber_dynamics.model import LearnedDynamics

    batches = expansion_batches(expansions, seed)
    edges = sum(len(b) for b in batches)
    learned = LearnedDynamics(load_robot("talos"))
    for batch in batches[:20]:
        learned.predict(batch)
    wall, cpu = [], []
    calls = learned.calls
    for _ in range(passes):
        started, cpu_started = time.perf_counter(), time.thread_time()
        results = [learned.predict(batch) for batch in batches]
        wall.append(time.perf_counter() - started)
        cpu.append(time.thread_time() - cpu_started)
    grouped = [[t for batch in batches[k:k + group] for t in batch] for k in range(0, len(batches), group)]
    grouped_cpu = []
    for _ in range(passes):
        cpu_started = time.thread_time()
        for batch in grouped:
            learned.predict(batch)
        grouped_cpu.append(time.thread_time() - cpu_started)
    if dump:
        np.savez(dump, **{key: np.concatenate([getattr(r, key) for r in results])
                          for key in ("probability", "objective", "com", "com_velocity", "feasible", "categories")})
    return {"plugin": clamber_dynamics.__file__, "expansions": len(batches), "edges": edges,
            "network_calls_per_expansion": (learned.calls - calls) / (passes * len(batches)),
            "us_per_edge": [1e6 * t / edges for t in wall], "cpu_us_per_edge": [1e6 * t / edges for t in cpu],
            "grouped_cpu_us_per_edge": [1e6 * t / edges for t in grouped_cpu]}


def baseline_tree(revision: str, folder: Path) -> Path:
    """``plugins/clamber_dynamics`` as of ``revision`` (``git archive``) under ``folder/plugins``."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision, "plugins/clamber_dynamics"],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder / "plugins"


def _child(plugins: Path | None, expansions: int, seed: int, passes: int, dump: Path, group: int) -> dict:
    """:func:`time_predict` in a fresh process; ``plugins`` first on its path (the baseline) or this checkout's."""
    env = dict(os.environ)
    if plugins is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(plugins), env.get("PYTHONPATH", "")])
    run = subprocess.run([sys.executable, __file__, "--predict-child", "--expansions", str(expansions),
                          "--seed", str(seed), "--passes", str(passes), "--dump", str(dump), "--group", str(group)],
                         check=True, capture_output=True, text=True, env=env)
    result = json.loads(run.stdout)
    expected = str(plugins) if plugins is not None else str(ROOT / "plugins")
    if not result["plugin"].startswith(expected):
        raise RuntimeError(f"imported {result['plugin']}, not the tree at {expected}")
    return result


def bench_network(expansions: int, seed: int, rounds: int, passes: int, baseline: str, group: int) -> dict:
    """µs per edge of ``LearnedDynamics.predict`` (one batch per expansion): this checkout and ``baseline``.

    Each round runs one fresh process per revision (the order alternating
    between rounds), each timing ``passes`` passes over the same batches;
    a revision's figure is the median over all its passes. Wall time, and the
    process's CPU time (on a shared machine: what the call itself costs,
    without the waits for a core). The predictions of the two revisions are
    compared edge by edge.
    """
    runs: dict[str, list[dict]] = {"new": [], "old": []}
    with tempfile.TemporaryDirectory() as folder:
        trees = {"new": None, "old": baseline_tree(baseline, Path(folder))}
        dumps = {name: Path(folder) / f"{name}.npz" for name in trees}
        for k in range(rounds):
            for name in (("old", "new") if k % 2 else ("new", "old")):
                runs[name].append(_child(trees[name], expansions, seed, passes, dumps[name], group))
            print(f"bench_dynamics: round {k + 1}/{rounds}: " + ", ".join(
                f"{name} {np.median(r[-1]['cpu_us_per_edge']):.2f}" for name, r in runs.items())
                + " µs CPU/edge", file=sys.stderr, flush=True)
        with np.load(dumps["new"]) as new, np.load(dumps["old"]) as old:
            agreement = {
                "categories_equal": bool(np.array_equal(new["categories"], old["categories"])),
                "verdicts_differing": int(np.count_nonzero(new["feasible"] != old["feasible"])),
                "max_probability_difference": float(np.max(np.abs(new["probability"] - old["probability"]))),
                **{f"max_{key}_difference": float(np.max(np.abs(new[key] - old[key])))
                   for key in ("objective", "com", "com_velocity")}}
    out: dict = {"baseline": baseline, "expansions": runs["new"][0]["expansions"], "edges": runs["new"][0]["edges"],
                 "network_calls_per_expansion": runs["new"][0]["network_calls_per_expansion"]}
    for name, prefix in (("new", ""), ("old", "baseline_")):
        for key in ("us_per_edge", "cpu_us_per_edge", "grouped_cpu_us_per_edge"):
            out[prefix + key] = float(np.median([v for r in runs[name] for v in r[key]]))
    out["ratio_new_to_old"] = out["us_per_edge"] / out["baseline_us_per_edge"]
    out["cpu_ratio_new_to_old"] = out["cpu_us_per_edge"] / out["baseline_cpu_us_per_edge"]
    out["expansions_per_grouped_call"] = group
    out["grouped_cpu_ratio_new_to_old"] = out["grouped_cpu_us_per_edge"] / out["baseline_grouped_cpu_us_per_edge"]
    out["agreement"] = agreement
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transitions", type=int, default=200)
    parser.add_argument("--expansions", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--network-only", action="store_true", help="skip (a), the optimizer")
    parser.add_argument("--baseline", default=BASELINE, help=f"revision timed beside this checkout ({BASELINE})")
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--passes", type=int, default=3, help="timed passes per process")
    parser.add_argument("--group", type=int, default=8, help="expansions per call of the grouped passes")
    parser.add_argument("--predict-child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--dump", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.predict_child:
        json.dump(time_predict(args.expansions, args.seed, args.passes, args.dump, args.group), sys.stdout)
        return 0
    report: dict = {"machine": {"python": platform.python_version(), "processor": platform.processor(),
                                "machine": platform.machine(), "load_average": list(os.getloadavg())}}
    if not args.network_only:
        print("bench_dynamics: optimizer", file=sys.stderr, flush=True)
        report["optimizer"] = bench_optimizer(args.transitions, args.seed)
    print("bench_dynamics: network", file=sys.stderr, flush=True)
    report["network"] = bench_network(args.expansions, args.seed, args.rounds, args.passes, args.baseline,
                                      args.group)
    if not args.network_only:
        report["speedup_optimizer_over_network"] = (report["optimizer"]["ms_per_transition_mean"] * 1000.0
                                                    / report["network"]["us_per_edge"])
    json.dump(report, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
