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
    dissertation: about 0.1 ms per query), and the ratio to (a). In the same
    run, the reference path it replaced: the same call with the networks run
    through their torch modules, one ``CategoryModel.predict`` per category
    (as training evaluates them), and the speed-up of the fused float32 pass
    (``FusedNetworks``) over it;

The planners of §6.7 are compared in ``benchmarks/bench_dynamics_planners.py``.

Prints one JSON object on stdout, progress on stderr. Usage::

    .venv/bin/python benchmarks/bench_dynamics.py [--transitions 200] [--expansions 200] [--network-only]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections import defaultdict

import numpy as np

from clamber.model.robot import load_robot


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


class _TorchModules:
    """The reference network path for ``LearnedDynamics.networks``: per category, the torch modules.

    ``CategoryModel.predict`` (the classifier and regressor :class:`Mlp` modules of
    Fig. 6.5, as training evaluates them) on the rows of each category present —
    what ``LearnedDynamics`` called before ``FusedNetworks``.
    """

    def __init__(self, models: dict) -> None:
        self.models = models

    def predict(self, inputs: np.ndarray, categories: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from clamber_dynamics.categories import DIMENSIONS

        probability, outputs = np.empty(len(categories)), np.empty((len(categories), 7))
        for c in np.unique(categories).tolist():
            rows = np.flatnonzero(categories == c)
            probability[rows], outputs[rows] = self.models[c].predict(inputs[rows, :DIMENSIONS[c]])
        return probability, outputs


def bench_network(expansions: int, seed: int, rounds: int = 3) -> dict:
    """µs per edge of ``LearnedDynamics.predict`` (one batch per expansion), fused and reference networks.

    The two are timed in alternation, ``rounds`` passes each over the same
    batches; each figure is the median pass (the machine may be shared). Wall
    time (``us_per_edge``) and this thread's CPU time (``cpu_us_per_edge``:
    on a shared machine, what the call itself costs, without the waits for a
    core).
    """
    from clamber.builtin.transition import ContactProjection
    from clamber.interfaces import PlanningContext
    from clamber.scenes import load_scene
    from clamber.model.types import State
    from clamber_dynamics.model import LearnedDynamics

    context = PlanningContext(load_scene("rubble_corridor", seed), load_robot("talos"), seed)
    model = ContactProjection(ContactProjection.Config(), context)
    learned = LearnedDynamics(context.robot)
    reference = LearnedDynamics(context.robot)
    reference.networks = _TorchModules(reference.models)
    rng = np.random.default_rng(seed)
    batches = []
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
    edges = sum(len(b) for b in batches)
    difference = 0.0
    for batch in batches[:20]:                        # warm-up (model loading, torch init), and agreement
        fast, slow = learned.predict(batch), reference.predict(batch)
        difference = max(difference, float(np.max(np.abs(fast.probability - slow.probability))))
    times: dict[str, list[float]] = {"fused": [], "reference": []}
    cpu: dict[str, list[float]] = {"fused": [], "reference": []}
    calls_before = learned.calls
    for _ in range(rounds):
        for name, dynamics in (("reference", reference), ("fused", learned)):
            started, cpu_started = time.perf_counter(), time.thread_time()
            for batch in batches:
                dynamics.predict(batch)
            times[name].append(time.perf_counter() - started)
            cpu[name].append(time.thread_time() - cpu_started)
    fused, slow = float(np.median(times["fused"])), float(np.median(times["reference"]))
    return {"expansions": len(batches), "edges": edges, "mean_edges_per_expansion": edges / len(batches),
            "network_calls_per_expansion": (learned.calls - calls_before) / (rounds * len(batches)),
            "us_per_edge": 1e6 * fused / edges, "ms_per_expansion": 1000 * fused / len(batches),
            "reference_us_per_edge": 1e6 * slow / edges, "speedup_over_reference": slow / fused,
            "cpu_us_per_edge": 1e6 * float(np.median(cpu["fused"])) / edges,
            "reference_cpu_us_per_edge": 1e6 * float(np.median(cpu["reference"])) / edges,
            "us_per_edge_rounds": [1e6 * t / edges for t in times["fused"]],
            "reference_us_per_edge_rounds": [1e6 * t / edges for t in times["reference"]],
            "max_probability_difference": difference}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transitions", type=int, default=200)
    parser.add_argument("--expansions", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--network-only", action="store_true", help="skip (a), the optimizer")
    args = parser.parse_args()
    report: dict = {"machine": {"python": platform.python_version(), "processor": platform.processor(),
                                "machine": platform.machine(), "load_average": list(os.getloadavg())}}
    if not args.network_only:
        print("bench_dynamics: optimizer", file=sys.stderr, flush=True)
        report["optimizer"] = bench_optimizer(args.transitions, args.seed)
    print("bench_dynamics: network", file=sys.stderr, flush=True)
    report["network"] = bench_network(args.expansions, args.seed)
    if not args.network_only:
        report["speedup_optimizer_over_network"] = (report["optimizer"]["ms_per_transition_mean"] * 1000.0
                                                    / report["network"]["us_per_edge"])
    json.dump(report, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
