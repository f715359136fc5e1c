#!/usr/bin/env python
"""Retrieval time per query environment (issue 11 target: ≤ 0.2 s for a 200-plan library).

One retrieval = the query environment's contact regions (§4.5.1, not cached: every query is a fresh
environment) + the rigid alignment of every stored plan (Eqs. 4.5–4.8, batched) + Alg. 3's order,
i.e. :func:`clamber_library.retrieval.retrieve`; each stage is timed on its own (process CPU time, the
steadier figure on a shared VM, and wall time for the whole). With a library file, the library's own
``candidates()`` (``plan_library=sqlite`` on a file of the first ``--plans`` plans) is timed too: as RA
uses it (the retrieval and the first candidate's plan: the others are built when read) and with every
candidate's plan built (what ``candidates()`` cost when it built them all at once), and the time to
open the file (read every stored sequence). The plans come from, in this order of preference:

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
import tempfile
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


def _subset_library(source: Path, count: int, folder: Path) -> Path:
    """A library file of the first ``count`` plans of ``source`` in ``folder`` (as Fig. 4.6's libraries)."""
    from clamber_library.datagen import library_subset

    path = folder / f"library_{count}.sqlite"
    library_subset(source, path, count)
    return path


def _cpu(function: Any, *args: Any) -> tuple[Any, float]:
    """``function(*args)`` and the process CPU time it took."""
    started = time.process_time()
    result = function(*args)
    return result, time.process_time() - started


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--library", type=Path, default=None, help="a library file (default: the shipped one)")
    parser.add_argument("--data", type=Path, default=None, help="a `clamber datagen library` folder")
    parser.add_argument("--plans", type=int, default=200)
    parser.add_argument("--queries", type=int, default=10)
    args = parser.parse_args(argv)

    from clamber.interfaces import PlanningContext
    from clamber.model.robot import load_robot
    from clamber.scenes import load_scene
    from clamber_library.datagen import TEST_SEEDS
    from clamber_library.library import SqliteConfig, SqlitePlanLibrary
    from clamber_library.regions import compute_regions
    from clamber_library.retrieval import alg3_order, align_plans, retrieve
    from clamber_library.store import PlanStore

    library = args.library or (SHIPPED if SHIPPED.is_file() else None)
    folder = tempfile.TemporaryDirectory(prefix="bench-retrieval-")
    subset = None
    if library is not None:
        sequences, clusters = _library(library)
        source = f"library {library} ({len(sequences)} plans)"
        if len(sequences) >= args.plans:
            subset = _subset_library(library, args.plans, Path(folder.name))
        else:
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
    stages: dict[str, list[float]] = {name: [] for name in ("regions", "alignment", "order", "retrieval",
                                                            "retrieval wall")}
    if subset is not None:
        stages.update({"open": [], "candidates (RA: first plan built)": [], "candidates, every plan built": []})
    found = []
    retrieve(load_scene("random_surfaces", TEST_SEEDS.start), robot, sequences, clusters)   # warm-up (imports)
    for seed in TEST_SEEDS[:args.queries]:
        environment = load_scene("random_surfaces", seed)
        regions, regions_s = _cpu(compute_regions, environment, robot)
        alignment, align_s = _cpu(align_plans, sequences, regions)
        order, order_s = _cpu(alg3_order, alignment.scores, clusters)
        fresh = load_scene("random_surfaces", seed)
        started = time.perf_counter()
        _, whole_s = _cpu(retrieve, fresh, robot, sequences, clusters)
        stages["retrieval wall"].append(time.perf_counter() - started)
        for name, value in (("regions", regions_s), ("alignment", align_s), ("order", order_s),
                            ("retrieval", whole_s)):
            stages[name].append(value)
        found.append(len(order))
        line = f"  seed {seed}: {len(regions)} regions, {len(order)} plans retrieved; CPU regions {regions_s:.3f} s, " \
            f"alignment {align_s:.3f} s, order {order_s:.4f} s; retrieve() {whole_s:.3f} s " \
            f"(wall {stages['retrieval wall'][-1]:.3f} s)"
        if subset is not None:
            store, open_s = _cpu(PlanStore, subset, "talos")
            store.close()
            stages["open"].append(open_s)
            for name, every in (("candidates (RA: first plan built)", False), ("candidates, every plan built", True)):
                query = load_scene("random_surfaces", seed)
                plans = SqlitePlanLibrary(SqliteConfig(path=str(subset)), PlanningContext(query, robot))
                plans.store   # opened outside the timing
                started = time.process_time()
                candidates = plans.candidates(query)
                built = list(candidates) if every else candidates[:1]
                stages[name].append(time.process_time() - started)
                assert len(built) == (len(order) if every else min(1, len(order)))
                plans.close()
            line += f"; candidates() {stages['candidates (RA: first plan built)'][-1]:.3f} s, every plan built " \
                f"{stages['candidates, every plan built'][-1]:.3f} s; open {open_s:.3f} s"
        print(line)
    medians = ", ".join(f"{name} {statistics.median(values):.3f} s" for name, values in stages.items())
    print(f"median per query (CPU unless wall): {medians}; target: retrieval <= 0.2 s; "
          f"plans retrieved per query: median {statistics.median(found)}")
    folder.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
