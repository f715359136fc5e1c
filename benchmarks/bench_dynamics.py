#!/usr/bin/env python
"""Benchmark of clamber_dynamics (Ch. VI) — a script, not a test.

Measures, in one run on one machine:

(a) the centroidal optimizer (§6.3) per contact transition: wall time per
    solve by category, on random training-style transitions (the
    dissertation: "in the order of 100 ms" with Ipopt);
(b) the learned model per edge: the successors of real planner expansions
    (the default transition model on ``rubble_corridor``) predicted in one
    batch per expansion, µs per edge (the dissertation: about 0.1 ms per
    query), and the ratio to (a);
(c) the planners of §6.7 on ``steep_slope`` and ``rubble_field`` (``--seeds``):
    ``experiment=ch6_dynamic`` against ``experiment=ch6_quasistatic_baseline``; on
    ``wide_gap`` ``ch6_dynamic_wide_gap`` against ``ch6_quasistatic_wide_gap`` (both
    with the large-step transition model; the latter also with the default one);
    for each, the status, validation, planning time, dynamics-optimization
    time and the whole-sequence objective (the quasi-static plan's contact
    sequence is optimized afterwards, as in §6.7).

Prints one JSON object on stdout, progress on stderr. Usage::

    .venv/bin/python benchmarks/bench_dynamics.py [--transitions 200] [--expansions 200] [--seeds 2]
                                                  [--time-limit 30] [--skip-planners]
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections import defaultdict
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np

from clamber.robot import load_robot


def bench_optimizer(n: int, seed: int) -> dict:
    from clamber_dynamics.categories import category_of
    from clamber_dynamics.optimizer import OptimizerSettings
    from clamber_dynamics.sampling import SamplerSettings, candidate_transitions, random_environment
    from clamber_dynamics.sequence import nominal_com, transition_problem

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


def bench_network(expansions: int, seed: int) -> dict:
    from clamber.builtin.transition import ContactProjection
    from clamber.interfaces import PlanningContext
    from clamber.scenes import load_scene
    from clamber_dynamics.model import LearnedDynamics

    context = PlanningContext(load_scene("rubble_corridor", seed), load_robot("talos"), seed)
    model = ContactProjection(ContactProjection.Config(), context)
    learned = LearnedDynamics(context.robot)
    rng = np.random.default_rng(seed)
    frontier = [context.environment.start]
    batches = []
    from clamber.types import State

    state = State(context.environment.start)
    while len(batches) < expansions:
        candidates = model.candidates(state)
        if not candidates:
            state = State(context.environment.start)
            continue
        batches.append(candidates)
        state = candidates[int(rng.integers(len(candidates)))].child
        if rng.random() < 0.1:
            state = State(frontier[0])
    learned.predict(batches[0])                       # warm-up (model loading, torch init)
    started = time.perf_counter()
    calls_before = learned.calls
    for batch in batches:
        learned.predict(batch)
    elapsed = time.perf_counter() - started
    edges = sum(len(b) for b in batches)
    return {"expansions": len(batches), "edges": edges, "mean_edges_per_expansion": edges / len(batches),
            "network_calls_per_expansion": (learned.calls - calls_before) / len(batches),
            "us_per_edge": 1e6 * elapsed / edges, "ms_per_expansion": 1000 * elapsed / len(batches)}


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
    parser.add_argument("--transitions", type=int, default=200)
    parser.add_argument("--expansions", type=int, default=200)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--time-limit", type=float, default=30.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip-planners", action="store_true")
    args = parser.parse_args()
    report: dict = {"machine": {"python": platform.python_version(), "processor": platform.processor(),
                                "machine": platform.machine()}}
    print("bench_dynamics: optimizer", file=sys.stderr, flush=True)
    report["optimizer"] = bench_optimizer(args.transitions, args.seed)
    print("bench_dynamics: network", file=sys.stderr, flush=True)
    report["network"] = bench_network(args.expansions, args.seed)
    report["speedup_optimizer_over_network"] = (report["optimizer"]["ms_per_transition_mean"] * 1000.0
                                                / report["network"]["us_per_edge"])
    if not args.skip_planners:
        report["planners"] = bench_planners(args.seeds, args.time_limit)
    json.dump(report, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
