"""``clamber datagen dynamics``: labelled contact transitions, sharded, resumable, seeded, parallel.

Usage::

    clamber datagen dynamics [n=20000] [shards=80] [out=data/dynamics] [seed=0] [workers=<cores>]
                             [robot=talos] [backend=loky|ray|sequential] [range=START:STOP]

``n`` samples are split over ``shards`` shards; shard ``i`` is generated from
the seed sequence ``(seed, i)`` alone, so it is the same whichever machine or
worker makes it. Each shard is one ``shard_NNNNN.npz`` written atomically
(temporary file + rename); a finished shard is skipped on resume, a corrupt
one is reported and made again, so a killed run resumes where it stopped.
``manifest.json`` records the settings; resuming with other settings is an
error.

Parallelism: joblib over local cores (``backend=loky``, the default), or
``backend=ray`` (joblib's Ray backend; ``ray`` must be installed and a
cluster started — ``ray.init(address="auto")`` is used), or
``range=START:STOP`` to make only some shards: on a cluster, run the same
command as an array job, one range per node, on a shared ``out`` folder
(e.g. SLURM: ``range=$((ID*10)):$((ID*10+10))``); the shards are
independent and the files named by index, so nodes never collide.
"""
from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
import zipfile
from collections import Counter
from dataclasses import asdict
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from clamber.errors import InputError
from clamber.model.robot import RobotModel, load_robot
from clamber.model.types import HANDS

from clamber_dynamics.categories import CATEGORIES, DIMENSIONS, category_of, encode, encode_outputs
from clamber.physics.centroidal import OptimizerSettings, nominal_com
from clamber_dynamics.sampling import SamplerSettings, candidate_transitions, random_environment
from clamber_dynamics.sequence import transition_problem

DATA_FORMAT = "clamber.dynamics-data/1"
STATUS_CODES = {"optimal": 0, "iteration_limit": 1, "infeasible": 2, "solver_error": 3}


def label_shard(seed: int, shard: int, samples: int, robot: RobotModel,
                optimizer: OptimizerSettings | None = None,
                sampler: SamplerSettings | None = None) -> dict[str, np.ndarray]:
    """``samples`` labelled transitions of shard ``shard`` (arrays per category, see :func:`write_shard`)."""
    optimizer = optimizer or OptimizerSettings()
    sampler = sampler or SamplerSettings()
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(shard)]))
    records: dict[int, list[tuple[np.ndarray, int, np.ndarray, int, float]]] = {c: [] for c in CATEGORIES}
    counts: Counter[int] = Counter()
    visits: Counter[int] = Counter()          # states visited by number of palms in contact
    total = 0
    while total < samples:
        environment = random_environment(rng, sampler)
        stance, last = environment.start, None
        com, velocity = nominal_com(stance, robot), np.zeros(3)
        for _ in range(sampler.episode_steps):
            candidates = candidate_transitions(rng, environment, robot, stance, last, sampler)
            by_category: dict[int, list[int]] = {}
            for i, (ee, kind, child) in enumerate(candidates):
                by_category.setdefault(category_of(stance, ee, kind), []).append(i)
            chosen: list[int] = []
            while by_category and len(chosen) < sampler.branches:
                cats = sorted(by_category)
                weights = np.array([1.0 / (1.0 + counts[c]) for c in cats])
                category = cats[int(rng.choice(len(cats), p=weights / weights.sum()))]
                members = by_category[category]
                chosen.append(members.pop(int(rng.integers(len(members)))))
                if not members:
                    del by_category[category]
            feasible = []
            for i in chosen[:samples - total]:
                ee, kind, child = candidates[i]
                r0, v0 = com, velocity
                if rng.random() < sampler.perturb_probability:
                    r0 = com + rng.normal(0.0, sampler.perturb_com, size=3)
                    v0 = velocity + rng.normal(0.0, sampler.perturb_velocity, size=3)
                category, x, frame = encode(stance, child, ee, kind, r0, v0)
                problem = transition_problem(stance, child, ee, kind, robot, r0, v0, optimizer, environment)
                result = problem.solve()
                if result.feasible:
                    y = encode_outputs(frame, result.objective, result.final_com, result.final_com_velocity)
                    feasible.append((i, result))
                else:
                    y = np.full(7, np.nan)
                records[category].append((x, int(result.feasible), y, STATUS_CODES.get(result.status, 3),
                                          result.solve_time_s))
                counts[category] += 1
                total += 1
            if not feasible or total >= samples:
                break
            palms = [sum(h in candidates[i][2] for h in HANDS) for i, _ in feasible]
            weights = np.array([1.0 / (1.0 + visits[p]) for p in palms])
            pick = int(rng.choice(len(feasible), p=weights / weights.sum()))
            i, result = feasible[pick]
            visits[palms[pick]] += 1
            ee, _, stance = candidates[i]
            last, com, velocity = ee, result.final_com, result.final_com_velocity
    arrays: dict[str, np.ndarray] = {}
    for c in CATEGORIES:
        rows = records[c]
        arrays[f"x_{c}"] = np.array([r[0] for r in rows], dtype=np.float64).reshape(-1, DIMENSIONS[c])
        arrays[f"feasible_{c}"] = np.array([r[1] for r in rows], dtype=np.int8)
        arrays[f"y_{c}"] = np.array([r[2] for r in rows], dtype=np.float64).reshape(-1, 7)
        arrays[f"status_{c}"] = np.array([r[3] for r in rows], dtype=np.int8)
        arrays[f"time_{c}"] = np.array([r[4] for r in rows], dtype=np.float64)
    return arrays


def shard_path(out: Path, shard: int) -> Path:
    return out / f"shard_{shard:05d}.npz"


def write_shard(path: Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Atomically write one shard: arrays ``x_c, feasible_c, y_c, status_c, time_c`` per category + ``meta``."""
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".npz", dir=path.parent)
    os.close(handle)
    try:
        np.savez_compressed(temporary, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def read_shard(path: Path, robot: str | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """One shard's arrays and meta; raises ``ValueError`` naming the problem when it is corrupt."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{path}: unreadable ({type(exc).__name__}: {exc})") from None
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except (KeyError, json.JSONDecodeError):
        raise ValueError(f"{path}: no valid meta record") from None
    if meta.get("format") != DATA_FORMAT:
        raise ValueError(f"{path}: format {meta.get('format')!r}, expected {DATA_FORMAT!r}")
    if robot is not None and meta.get("robot") != robot:
        raise ValueError(f"{path}: data for robot {meta.get('robot')!r}, not {robot!r}")
    for c in CATEGORIES:
        x, f, y = arrays.get(f"x_{c}"), arrays.get(f"feasible_{c}"), arrays.get(f"y_{c}")
        if x is None or f is None or y is None or x.shape[1:] != (DIMENSIONS[c],) or len(f) != len(x) \
                or y.shape != (len(x), 7):
            raise ValueError(f"{path}: arrays of category {c} missing or of the wrong shape")
    return arrays, meta


def _make_shard(out: str, shard: int, samples: int, seed: int, robot_name: str) -> dict[str, Any]:
    started = time.perf_counter()
    robot = load_robot(robot_name)
    optimizer, sampler = OptimizerSettings(), SamplerSettings()
    arrays = label_shard(seed, shard, samples, robot, optimizer, sampler)
    elapsed = time.perf_counter() - started
    meta = {"format": DATA_FORMAT, "robot": robot.name, "mass": robot.mass, "seed": seed, "shard": shard,
            "samples": samples, "elapsed_s": elapsed, "optimizer": asdict(optimizer), "sampler": asdict(sampler)}
    write_shard(shard_path(Path(out), shard), arrays, meta)
    per_category = {c: int(len(arrays[f"x_{c}"])) for c in CATEGORIES}
    feasible = int(sum(int(arrays[f"feasible_{c}"].sum()) for c in CATEGORIES))
    return {"shard": shard, "elapsed_s": elapsed, "samples": samples, "feasible": feasible,
            "per_category": per_category}


def parse_options(argv: Sequence[str], allowed: dict[str, Any], command: str) -> dict[str, Any]:
    """``key=value`` options with defaults; unknown keys and bad values are one-line InputErrors."""
    options = dict(allowed)
    for item in argv:
        if "=" not in item:
            raise InputError(f"{command}: expected key=value, got {item!r}; options: {sorted(allowed)}")
        key, value = item.split("=", 1)
        if key not in allowed:
            raise InputError(f"{command}: unknown option {key!r}; options: {sorted(allowed)}")
        default = allowed[key]
        try:
            options[key] = type(default)(value) if default is not None and not isinstance(default, str) else value
        except ValueError:
            raise InputError(f"{command}: {key}={value!r} is not a {type(default).__name__}") from None
    return options


def main(argv: Sequence[str]) -> int:
    """``clamber datagen dynamics ...`` (see the module docstring)."""
    options = parse_options(argv, {"n": 20000, "shards": 0, "out": "data/dynamics", "seed": 0,
                                   "workers": os.cpu_count() or 1, "robot": "talos", "backend": "loky",
                                   "range": ""}, "datagen dynamics")
    n, seed = int(options["n"]), int(options["seed"])
    shards = int(options["shards"]) or max(1, math.ceil(n / 250))
    if n <= 0 or shards <= 0 or shards > n:
        raise InputError(f"datagen dynamics: need 0 < shards <= n, got n={n}, shards={shards}")
    robot = load_robot(str(options["robot"]))
    out = Path(str(options["out"]))
    out.mkdir(parents=True, exist_ok=True)
    manifest = {"format": DATA_FORMAT, "robot": robot.name, "n": n, "shards": shards, "seed": seed,
                "optimizer": asdict(OptimizerSettings()), "sampler": asdict(SamplerSettings())}
    manifest = json.loads(json.dumps(manifest))          # tuples as lists, as read back
    manifest_path = out / "manifest.json"
    if manifest_path.exists():
        try:
            previous = json.loads(manifest_path.read_text())
        except json.JSONDecodeError:
            raise InputError(f"{manifest_path}: not valid JSON; remove it to start afresh") from None
        if previous != manifest:
            changed = sorted(k for k in manifest if previous.get(k) != manifest[k])
            raise InputError(f"{manifest_path}: made with other settings ({', '.join(changed)}); "
                             f"use another out= or the same settings to resume")
    else:
        manifest_path.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    start, stop = 0, shards
    if options["range"]:
        try:
            start, stop = (int(v) for v in str(options["range"]).split(":"))
        except ValueError:
            raise InputError(f"datagen dynamics: range={options['range']!r} is not START:STOP") from None
        start, stop = max(0, start), min(shards, stop)
    sizes = [n // shards + (1 if i < n % shards else 0) for i in range(shards)]
    todo = []
    for i in range(start, stop):
        path = shard_path(out, i)
        if path.exists():
            try:
                read_shard(path, robot.name)
                continue
            except ValueError as exc:
                print(f"clamber: datagen dynamics: corrupt shard skipped and made again: {exc}", file=sys.stderr)
        todo.append(i)
    print(f"clamber: datagen dynamics: {len(todo)} of {stop - start} shards to make "
          f"({sum(sizes[i] for i in todo)} samples) -> {out}", file=sys.stderr, flush=True)
    started = time.perf_counter()
    done = 0
    for summary in _run(todo, sizes, str(out), seed, robot.name, int(options["workers"]), str(options["backend"])):
        done += 1
        rate = summary["samples"] / max(summary["elapsed_s"], 1e-9)
        print(f"clamber: datagen dynamics: shard {summary['shard']} done ({done}/{len(todo)}): "
              f"{summary['samples']} samples, {summary['feasible']} feasible, {rate:.1f}/s, "
              f"{time.perf_counter() - started:.0f} s elapsed", file=sys.stderr, flush=True)
    return 0


def _run(todo: list[int], sizes: list[int], out: str, seed: int, robot: str, workers: int,  # type: ignore[no-untyped-def]
         backend: str):
    if not todo:
        return iter(())
    if backend == "sequential" or workers <= 1 and backend != "ray":
        return (_make_shard(out, i, sizes[i], seed, robot) for i in todo)
    from joblib import Parallel, delayed, parallel_backend

    if backend == "ray":
        try:
            import ray
            from ray.util.joblib import register_ray
        except ImportError:
            raise InputError("datagen dynamics: backend=ray needs the 'ray' package") from None
        register_ray()
        if not ray.is_initialized():
            ray.init(address=os.environ.get("RAY_ADDRESS", "auto"))
    elif backend != "loky":
        raise InputError(f"datagen dynamics: unknown backend {backend!r}; available: loky, ray, sequential")

    def generate():  # type: ignore[no-untyped-def]
        with parallel_backend(backend, n_jobs=workers):
            yield from Parallel(return_as="generator_unordered")(
                delayed(_make_shard)(out, i, sizes[i], seed, robot) for i in todo)

    return generate()
