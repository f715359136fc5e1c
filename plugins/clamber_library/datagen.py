"""The ``library`` data kind: PFS plans on random environments of Ch. IV's family (§4.6), for the plan library.

``clamber datagen library [n=260] [out=data/library] [first_env=0] [time_limit=25] [driver options]`` —
the core driver (:mod:`clamber.data`, docs/data.md) shards, resumes, checks shards, reports progress,
writes ``manifest.json`` and runs the shards on joblib, Ray or Slurm. This module is the domain part:
each sample is one environment of the builtin seeded family ``scene`` (``random_surfaces``: randomly
tilted quadrilaterals that overlap and intersect, 2–4 m from start to goal, §4.6.1) planned from
scratch by PFS with the ``experiment=ch4_random_surfaces`` strategies (quasi-static), and every plan
found is checked by the independent validator (:func:`clamber.validate.validate_plan`).

Environment seeds are reserved: the library is built from seeds ``first_env + k`` (``k = 0 .. n-1``,
shard ``i`` of size ``s`` holding ``first_env + i·s .. first_env + i·s + s - 1``: leave ``shards=`` at
its default, one environment per shard, or give a count that divides ``n``); the experiment of
``experiment=ch4_library`` tests on :data:`TEST_SEEDS`, a disjoint fixed range.

A shard's arrays are the deterministic summary per environment (``env_seed``, ``found``,
``transitions``, ``cost``); its meta holds the SPEC plan document of every plan found (``plans``,
with their planning times: measurements, so not arrays) and the status of every environment.
``clamber train library data=DIR out=LIB`` (:func:`train_library`) writes a SQLite library from a
finished folder through the store of :mod:`clamber_library.store`.
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from clamber.app.arguments import Option
from clamber.data import DatasetSpec, Shard, ShardTask
from clamber.errors import InputError

DATA_FORMAT = "clamber.library-data/1"
#: the strategies the library's plans are made with (conf/experiment/ch4_random_surfaces.yaml)
EXPERIMENT = "ch4_random_surfaces"
#: environment seeds of the experiment's test environments: disjoint from every library seed below 100000
TEST_SEEDS = range(100000, 100100)
#: the last library seed allowed (``first_env + n - 1``), so that no library plan sees a test environment
LAST_LIBRARY_SEED = TEST_SEEDS.start - 1


def environment_seeds(task: ShardTask) -> list[int]:
    """The environment seeds of one shard: ``first_env + index·size + k``."""
    first = int(task.options["first_env"]) + task.index * task.size
    return list(range(first, first + task.size))


def feasibility_overrides(kinematics: bool) -> tuple[str, ...]:
    """The ``feasibility`` override of the library's PFS: quasi-static only (the preset's) or with whole-body IK.

    With ``kinematics`` every transition also passes the kinematics plugin's whole-body IK check
    (joint limits, self- and environment collision of the solved configuration) — the pipeline of
    §4.5.3 that RA checks its adapted plans with, so that the library holds plans a motion can follow.
    """
    return ("feasibility=[quasistatic,kinematics]",) if kinematics else ()


def plan_environment(scene: str, env_seed: int, time_limit: float, robot: str = "talos",
                     overrides: tuple[str, ...] = ()) -> tuple[dict[str, Any], bool]:
    """Plan one environment from scratch with the Ch. IV PFS preset; return (plan document, valid).

    The config is composed as ``clamber plan experiment=ch4_random_surfaces env=<scene> seed=<env_seed>
    [overrides]`` would compose it; the plan document is the one ``clamber plan`` writes (SPEC §2),
    with ``stats.validation`` set by the independent validator.
    """
    from clamber.app.cli import compose
    from clamber.app.compose import build_planner, finish_plan, load_env, robot_of
    from clamber.interfaces import SearchLimits

    started = time.monotonic()
    cfg, registry = compose([f"experiment={EXPERIMENT}", f"env={scene}", f"seed={env_seed}",
                             f"time_limit={time_limit}", f"robot={robot}", "plot=null", "progress=false",
                             *overrides])
    environment, robot = load_env(scene, env_seed), robot_of(cfg)
    limits = SearchLimits(time_limit=time_limit, started=started)
    outcome = build_planner(cfg, registry, environment, robot).plan(limits)
    document, report = finish_plan(outcome, cfg, registry, environment, robot)
    return document, outcome.status == "success" and report.ok


def make_shard(task: ShardTask) -> Shard:
    """Plan the shard's environments (:func:`environment_seeds`); keep every valid plan."""
    seeds = environment_seeds(task)
    found, transitions, cost, plans, statuses = [], [], [], [], {}
    for env_seed in seeds:
        document, valid = plan_environment(str(task.options["scene"]), env_seed, float(task.options["time_limit"]),
                                           str(task.options["robot"]),
                                           feasibility_overrides(bool(task.options["kinematics"])))
        statuses[str(env_seed)] = document["status"] if valid or document["status"] != "success" else "invalid"
        found.append(int(valid))
        transitions.append(len(document["transitions"]) if valid else 0)
        cost.append(document["solutions"][-1]["cost"] if valid else np.nan)
        if valid:
            plans.append({"env_seed": env_seed, "document": document})
    arrays = {"env_seed": np.array(seeds, dtype=np.int64), "found": np.array(found, dtype=np.int8),
              "transitions": np.array(transitions, dtype=np.int32), "cost": np.array(cost, dtype=np.float64)}
    return Shard(arrays, {"statuses": statuses, "plans": plans}, note=f"{sum(found)} of {len(seeds)} planned")


def settings(options: Mapping[str, Any]) -> dict[str, Any]:
    """The scene family, the robot, the experiment preset and the seed range: what defines the data."""
    from clamber.model.robot import load_robot
    from clamber.scenes import SCENES

    if options["scene"] not in SCENES:
        raise InputError(f"scene={options['scene']!r} is not a builtin scene; builtin: {sorted(SCENES)}")
    robot = load_robot(str(options["robot"]))
    return {"robot": robot.name, "experiment": EXPERIMENT, "test_seeds": [TEST_SEEDS.start, TEST_SEEDS.stop]}


def check_shard(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], options: Mapping[str, Any]) -> None:
    """The four summary arrays, one row per environment, and one plan document per environment found."""
    names = ("env_seed", "found", "transitions", "cost")
    if any(arrays.get(name) is None or arrays[name].shape != arrays["env_seed"].shape for name in names):
        raise ValueError(f"arrays {list(names)} missing or of different lengths")
    if int(arrays["env_seed"].max(initial=0)) > LAST_LIBRARY_SEED:
        raise ValueError(f"environment seed beyond {LAST_LIBRARY_SEED}: a test environment of ch4_library")
    if len(meta.get("plans", [])) != int(arrays["found"].sum()):
        raise ValueError("meta.plans does not hold one plan document per environment found")


def dataset_plans(dataset: Any) -> list[dict[str, Any]]:
    """Every plan document of a data folder, in environment-seed order."""
    plans = [plan for _, record in dataset for plan in record["meta"]["plans"]]
    return [plan["document"] for plan in sorted(plans, key=lambda plan: plan["env_seed"])]


def train_library(dataset: Any, options: Mapping[str, Any]) -> int:
    """``clamber train library data=DIR out=LIB [limit=N] [plans_dir=]``: the SQLite library of a data folder.

    ``out`` must not exist: the library (and its ``manifest``) is made from the data folder alone.

    The plans are taken in environment-seed order (the first ``limit`` when given); every plan is added through Alg. 2 (:meth:`SqlitePlanLibrary.add`: kept only when it is novel,
    d_min = 0.1) and the library is clustered (d_max = 0.5). ``plans_dir`` also writes each plan as a
    plan file ``<env_seed>.json``.
    """
    from clamber_library.store import build_library

    if Path(str(options["out"])).exists():
        raise InputError(f"train library: out={options['out']} exists; train writes a new library from the data "
                         "alone (remove the file, or add plans to it with clamber library add)")
    documents = dataset_plans(dataset)
    if options["limit"]:
        documents = documents[:int(options["limit"])]
    if not documents:
        raise InputError(f"train library: {dataset.path} holds no plan")
    if options["plans_dir"]:
        folder = Path(str(options["plans_dir"]))
        folder.mkdir(parents=True, exist_ok=True)
        for document in documents:
            seed = document["config"]["seed"]
            (folder / f"{seed:06d}.json").write_text(json.dumps(document) + "\n")
    started = time.perf_counter()
    summary = build_library(documents, Path(str(options["out"])), robot=str(options["robot"]))
    print(f"clamber: train library: {summary}")
    if options["manifest"]:
        manifest = library_manifest(dataset, documents, summary, time.perf_counter() - started, options)
        Path(str(options["manifest"])).write_text(json.dumps(manifest, indent=1) + "\n")
    return 0


def library_manifest(dataset: Any, documents: list[dict[str, Any]], summary: Any, build_s: float,
                     options: Mapping[str, Any]) -> dict[str, Any]:
    """How a library was built: the data run (command, seeds, planner, times, machine) and the build's counts."""
    import os
    import platform
    import sys

    data = dataset.manifest or {}
    shards = data.get("shards_made", {})
    kind = dataset.options
    first, n = int(kind["first_env"]), int(data.get("n", len(documents)))
    seconds = [float(entry["seconds"]) for entry in shards.values()]
    times = sorted(float(d["stats"]["planning_time_s"]) for d in documents)
    statuses: dict[str, int] = {}
    for _, record in dataset:
        for status in record["meta"]["statuses"].values():
            statuses[status] = statuses.get(status, 0) + 1
    made = sorted(entry["made"] for entry in shards.values())
    return {
        "format": "clamber.library-manifest/1",
        "library": Path(str(options["out"])).name, "robot": str(options["robot"]),
        "bytes": Path(str(options["out"])).stat().st_size,
        "commands": [f"clamber datagen library n={n} first_env={first} time_limit={kind['time_limit']:g} "
                     f"scene={kind['scene']} robot={kind['robot']} kinematics={str(kind['kinematics']).lower()} "
                     "workers=1 out=DATA",
                     f"clamber train library data=DATA out={options['out']} limit={options['limit']} "
                     f"manifest={options['manifest']}"],
        "environments": {"scene": kind["scene"], "seeds": [first, first + n - 1],
                         "test_seeds_reserved": [TEST_SEEDS.start, TEST_SEEDS.stop - 1]},
        "planner": {"experiment": EXPERIMENT, "time_limit_s": kind["time_limit"],
                    "config": {key: documents[0]["config"].get(key) for key in
                               ("planner", "search", "heuristic", "edge_cost", "transition", "feasibility")}},
        "counts": {"environments": sum(statuses.values()), "statuses": statuses, "plans_valid": len(documents),
                   "plans_added_novel": summary.added, "library_size": summary.size, "clusters": summary.clusters},
        "times": {"datagen_shard_seconds_total": sum(seconds), "planning_time_s_median":
                  times[len(times) // 2] if times else None, "first_shard_made": made[0] if made else None,
                  "last_shard_made": made[-1] if made else None, "build_s": build_s},
        "data": {"format": data.get("format"), "backend": data.get("backend"), "versions": data.get("versions"),
                 "settings": data.get("settings"), "sha256_of_shards": dataset.sha256},
        "machine": {"platform": platform.platform(), "python": sys.version.split()[0], "cpus": os.cpu_count()},
    }


TRAIN_OPTIONS = {
    "out": Option("library.sqlite", str, help="the SQLite library file to write (must not exist)"),
    "robot": Option("talos", str, help="robot the plans must be for"),
    "plans_dir": Option("", str, help="also write every plan as <env_seed>.json into this folder"),
    "limit": Option(0, int, ge=0, help="only the plans of the first environments (0: every plan)"),
    "manifest": Option("", str, help="also write how the library was built as this JSON file"),
}


def library_subset(source: str | Path, out: str | Path, size: int, robot: str = "talos") -> int:
    """A library of the first ``size`` plans (by id) of the library ``source`` (Fig. 4.6's library sizes).

    The plans keep their environments and provenance; the new library is clustered as ``source`` is.
    Returns its size (``size``, or fewer when ``source`` holds fewer plans).
    """
    from clamber_library.store import PlanStore

    origin = PlanStore(source, robot=robot)
    subset = PlanStore(out, robot=robot, create=True)
    try:
        for plan_id in origin.ids[:size]:
            plan, _ = origin.plan(plan_id)
            environment = dict(plan.provenance.get("environment") or {})
            environment["document"] = origin.environment_document(environment.get("sha256"))
            subset.add(type(plan)(plan.stances, plan.actions, plan.robot,
                                  {**dict(plan.provenance), "environment": environment}, plan.trajectory), 0.0)
        subset.recluster()
        return len(subset)
    finally:
        origin.close()
        subset.close()

LIBRARY_DATA = DatasetSpec(
    kind="library", format=DATA_FORMAT,
    description="PFS plans on random tilted-quadrilateral environments (Ch. IV §4.6), for the plan library",
    make_shard=make_shard,
    options={"robot": Option("talos", str, help="robot the plans are for"),
             "scene": Option("random_surfaces", str, help="builtin seeded scene family planned"),
             "first_env": Option(0, int, ge=0, le=LAST_LIBRARY_SEED, help="first environment seed"),
             "time_limit": Option(25.0, float, gt=0, help="PFS seconds per environment"),
             "kinematics": Option(False, bool, help="PFS also checks every transition by whole-body IK "
                                                    "(feasibility=[quasistatic,kinematics])")},
    settings=settings, check_shard=check_shard, train=train_library, train_options=TRAIN_OPTIONS,
    default_n=260, shard_size=1)
