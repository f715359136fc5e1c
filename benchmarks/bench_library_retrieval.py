#!/usr/bin/env python
"""Retrieval time per query environment (issue 11 target: ≤ 0.2 s for a 200-plan library).

One retrieval = the query environment's contact regions (§4.5.1, not cached: every query is a fresh
environment) + the rigid alignment of every stored plan (Eqs. 4.5–4.8, batched) + Alg. 3's order,
i.e. :func:`clamber_library.retrieval.retrieve`. The plans come from, in this order of preference:

* ``--library PATH`` or the shipped ``plugins/clamber_library/libraries/talos/library.sqlite``
  (its stored aligned sequences and cluster table);
* ``--data DIR``: a ``clamber datagen library`` folder (every plan found);
* PFS plans of a few builtin scenes (first solution each).

Wall-clock and process CPU time are both printed (on a shared VM the CPU time is the steadier figure).
When there are fewer than ``--plans`` plans, copies of them with every contact after the start feet
moved by N(0, 3 cm) in xy fill the library (seeded); each original and its copies form one cluster.
The queries are Ch. IV test environments (``random_surfaces`` seeds from 100000, disjoint from the
library's). ::

    .venv/bin/python benchmarks/bench_library_retrieval.py --plans 200 --queries 10
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "plugins" / "clamber_library" / "libraries" / "talos" / "library.sqlite"
SCENES = ("flat", "stairs", "rubble_field", "walk_flat_with_wall", "rubble_corridor")


def _scene_plans() -> list[Any]:
    """Aligned sequences of PFS plans (first solution) of :data:`SCENES`."""
    from clamber.app.cli import compose
    from clamber.app.compose import build_planner, load_env, robot_of
    from clamber.interfaces import SearchLimits
    from clamber_library.sequence import aligned_sequence

    sequences = []
    for scene in SCENES:
        cfg, registry = compose([f"env={scene}", "time_limit=20", "search.stop_at_first=true", "plot=null",
                                 "progress=false"])
        outcome = build_planner(cfg, registry, load_env(scene, 0), robot_of(cfg)).plan(SearchLimits(time_limit=20.0))
        if outcome.status == "success":
            sequences.append(aligned_sequence(outcome.stances)[0])
    return sequences


def _data_plans(folder: Path) -> list[Any]:
    """Aligned sequences of every plan of a ``clamber datagen library`` folder."""
    from clamber.data.dataset import open_dataset
    from clamber.formats.plan import stance_from_document
    from clamber_library.datagen import LIBRARY_DATA, dataset_plans
    from clamber_library.sequence import aligned_sequence

    documents = dataset_plans(open_dataset(folder, LIBRARY_DATA))
    return [aligned_sequence([stance_from_document(s) for s in d["stances"]])[0] for d in documents]


def _library(path: Path) -> tuple[list[Any], list[Any]]:
    """The stored sequences of a library file and its clusters, members as indices into the sequences."""
    from clamber.interfaces.plan_library import PlanCluster
    from clamber_library.store import PlanStore

    store = PlanStore(path, robot="talos")
    position = {plan_id: index for index, plan_id in enumerate(store.ids)}
    clusters = [PlanCluster(g.cluster, position[g.representative], tuple(position[m] for m in g.members),
                            g.diameter) for g in store.clusters()]
    return list(store.sequences), clusters


def _trimmed(clusters: list[Any], count: int) -> list[Any]:
    """The clusters of the first ``count`` plans: members beyond are dropped, a dropped medoid replaced by the first."""
    from clamber.interfaces.plan_library import PlanCluster

    out = []
    for c in clusters:
        members = tuple(m for m in c.members if m < count)
        if members:
            out.append(PlanCluster(c.cluster, c.representative if c.representative < count else members[0], members,
                                   c.diameter))
    return out


def _fill(sequences: list[Any], count: int, seed: int = 0) -> tuple[list[Any], list[Any]]:
    """``count`` plans: ``sequences`` and perturbed copies; one cluster per original and its copies."""
    from clamber.interfaces.plan_library import PlanCluster
    from clamber_library.sequence import ContactSequence

    rng = np.random.default_rng(seed)
    plans, members = list(sequences[:count]), [[k] for k in range(min(count, len(sequences)))]
    while len(plans) < count:
        k = len(plans) % len(sequences)
        s = sequences[k]
        noise = rng.normal(0.0, 0.03, s.positions.shape) * [1.0, 1.0, 0.0]
        noise[list(s.start_feet)] = 0.0
        plans.append(ContactSequence(s.positions + noise, s.rotations, s.effectors, s.stance_contacts, s.start_feet,
                                     s.goal_feet, s.length, s.surfaces))
        members[k].append(len(plans) - 1)
    return plans, [PlanCluster(k, m[0], tuple(m), 0.0) for k, m in enumerate(members)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--library", type=Path, default=None, help="a library file (default: the shipped one)")
    parser.add_argument("--data", type=Path, default=None, help="a `clamber datagen library` folder")
    parser.add_argument("--plans", type=int, default=200)
    parser.add_argument("--queries", type=int, default=10)
    args = parser.parse_args(argv)

    from clamber.model.robot import load_robot
    from clamber.scenes import load_scene
    from clamber_library.datagen import TEST_SEEDS
    from clamber_library.regions import compute_regions
    from clamber_library.retrieval import align_plans, retrieve

    library = args.library or (SHIPPED if SHIPPED.is_file() else None)
    if library is not None:
        sequences, clusters = _library(library)
        source = f"library {library} ({len(sequences)} plans)"
        if len(sequences) < args.plans:
            sequences, clusters = _fill(sequences, args.plans)
        sequences, clusters = sequences[:args.plans], _trimmed(clusters, args.plans)
    else:
        originals = _data_plans(args.data) if args.data else _scene_plans()
        copies = max(0, args.plans - len(originals))
        source = f"{min(len(originals), args.plans)} plans of {args.data or ', '.join(SCENES)}" + \
            (f" and {copies} perturbed copies" if copies else "") + ", one cluster per plan and its copies"
        sequences, clusters = _fill(originals, args.plans)
    robot = load_robot("talos")
    contacts = sum(len(s) for s in sequences)
    print(f"plans: {len(sequences)} ({contacts} contacts) from {source}; queries: random_surfaces seeds "
          f"{TEST_SEEDS.start}..{TEST_SEEDS.start + args.queries - 1}")
    totals, cpu, regions_s, align_s, found = [], [], [], [], []
    retrieve(load_scene("random_surfaces", TEST_SEEDS.start), robot, sequences, clusters)   # warm-up (imports)
    for seed in TEST_SEEDS[:args.queries]:
        environment = load_scene("random_surfaces", seed)
        started, started_cpu = time.perf_counter(), time.process_time()
        order = retrieve(environment, robot, sequences, clusters)
        totals.append(time.perf_counter() - started)
        cpu.append(time.process_time() - started_cpu)
        found.append(len(order))
        fresh = load_scene("random_surfaces", seed)
        started = time.perf_counter()
        regions = compute_regions(fresh, robot)
        regions_s.append(time.perf_counter() - started)
        started = time.perf_counter()
        align_plans(sequences, regions)
        align_s.append(time.perf_counter() - started)
        print(f"  seed {seed}: {len(regions)} regions, {len(order)} plans retrieved, {totals[-1]:.3f} s "
              f"(CPU {cpu[-1]:.3f} s; regions {regions_s[-1]:.3f} s, alignment {align_s[-1]:.3f} s)")
    print(f"retrieval per query: median {statistics.median(totals):.3f} s, max {max(totals):.3f} s, "
          f"CPU median {statistics.median(cpu):.3f} s "
          f"(regions median {statistics.median(regions_s):.3f} s, alignment median {statistics.median(align_s):.3f} s);"
          f" target <= 0.2 s; plans retrieved per query: median {statistics.median(found)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
