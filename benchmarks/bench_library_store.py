#!/usr/bin/env python
"""Benchmark of the plan library's store and clustering (Ch. IV §4.4) — a script, not a test.

1. Clustering (§4.4.2) of a library of ≥ 100 plans with both methods of
   :mod:`clamber_library.cluster` — complete linkage cut at d_max and the
   text's K = 1, 2, … k-medoids schedule: time, number of clusters, largest
   diameter, and the Eq. 4.3 distance matrix's own time.
2. ``add()`` with Alg. 2's novelty test on a library of ``--size`` plans:
   the median and 95th percentile of one add, wall and CPU time (one SQLite transaction:
   re-read other writers' commits, the vectorised distance to every stored
   plan, the insert and the commit), for novel and rejected plans.

The library is the shipped one (``--library``) when given, otherwise
synthetic: seeded stepping-stone plans (:func:`clamber.testing.library.stepping_problem`,
3–12 steps, a fifth with a palm) and jittered copies, added through Alg. 2
until ``--size`` plans are stored.

Usage::

    .venv/bin/python benchmarks/bench_library_store.py --size 200
    .venv/bin/python benchmarks/bench_library_store.py --library plugins/clamber_library/libraries/talos/library.sqlite
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from clamber.testing.library import jitter_plan, stepping_problem
from clamber_library.cluster import METHODS, cluster
from clamber_library.distance import pairwise_hausdorff
from clamber_library.store import PlanStore


def synthetic_plans(seed: int):  # type: ignore[no-untyped-def]
    """An endless stream of stepping plans and jittered copies (novel or not: Alg. 2 decides)."""
    while True:
        _, plan = stepping_problem(seed, steps=3 + seed % 10, palm=seed % 5 == 2)
        yield plan
        yield jitter_plan(plan, 0.2)
        seed += 1


def synthetic_library(path: Path, size: int) -> PlanStore:
    store = PlanStore(path, robot="talos", create=True)
    for plan in synthetic_plans(0):
        if len(store) >= size:
            break
        store.add(plan)
    return store


def measure_clustering(store: PlanStore) -> dict[str, object]:
    started = time.perf_counter()
    distances = pairwise_hausdorff(store.stack, store.sequences)
    out: dict[str, object] = {"plans": len(store), "distance_matrix_s": time.perf_counter() - started}
    for method in METHODS:
        started = time.perf_counter()
        result = cluster(distances, method)
        elapsed = time.perf_counter() - started
        sizes = [len(result.members(k)) for k in range(len(result.medoids))]
        out[method] = {"time_s": elapsed, "clusters": len(result.medoids), "largest_diameter":
                       float(max(result.diameters)), "singletons": sum(1 for s in sizes if s == 1),
                       "largest_cluster": max(sizes)}
    return out


def measure_add(store: PlanStore, count: int) -> dict[str, object]:
    """Time ``count`` novel adds (fresh stepping plans) and ``count`` rejected ones (1 cm jitters of stored plans)."""
    before = len(store)
    novel, rejected = [], []
    for plan in synthetic_plans(10_000):
        if len(novel) >= count:
            break
        started, cpu = time.perf_counter(), time.process_time()
        added = store.add(plan)
        if added is not None:
            novel.append((time.perf_counter() - started, time.process_time() - cpu))
    for plan_id in store.ids[:count]:
        copy = jitter_plan(store.plan(plan_id)[0], 0.01)
        started, cpu = time.perf_counter(), time.process_time()
        assert store.add(copy) is None
        rejected.append((time.perf_counter() - started, time.process_time() - cpu))

    def summary(times: list[tuple[float, float]]) -> dict[str, float]:
        wall = sorted(t for t, _ in times)
        cpu = sorted(c for _, c in times)
        return {"n": len(times), "median_ms": 1e3 * statistics.median(wall),
                "p95_ms": 1e3 * wall[int(0.95 * (len(wall) - 1))], "cpu_median_ms": 1e3 * statistics.median(cpu)}

    return {"library_plans": [before, len(store)], "novel": summary(novel), "rejected": summary(rejected)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=200, help="synthetic library size")
    parser.add_argument("--library", default="", help="measure this library file (a copy is written to)")
    parser.add_argument("--adds", type=int, default=30, help="novel and rejected adds to time")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp())
    try:
        if args.library:
            shutil.copy(args.library, folder / "library.sqlite")
            store = PlanStore(folder / "library.sqlite")
        else:
            store = synthetic_library(folder / "library.sqlite", args.size)
        result = {"source": args.library or f"synthetic ({args.size} plans)", "clustering": measure_clustering(store)}
        result["add"] = measure_add(store, args.adds)
        print(json.dumps(result, indent=1))
    finally:
        shutil.rmtree(folder)


if __name__ == "__main__":
    main()
