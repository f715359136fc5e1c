"""The data-generation driver behind ``clamber datagen KIND``: shards, seeds, resume, manifest, progress.

``n`` samples are split over ``shards`` shards as evenly as possible; shard
``i`` is made from ``SeedSequence([seed, i])`` alone (:meth:`ShardTask.rng`),
so it is the same on any backend, worker or machine. On a rerun a finished
shard is checked (readable, its record matches the run, its SHA-256 matches
the manifest's) and skipped; a corrupt one is reported on stderr and made
again; a folder made with other settings is refused. ``manifest.json``
records the kind, its options and fixed settings, the seed, every finished
shard (file, samples, bytes, SHA-256, seconds, backend), the backend and the
versions of what made it. Progress goes to stderr, one line per shard.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import sys
import time
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

from clamber.app.arguments import Option
from clamber.data.backends import (
    BACKENDS,
    connect_ray,
    run_joblib,
    run_ray,
    run_slurm,
    sbatch_script,
    slurm_chunks,
    slurm_executor,
)
from clamber.data.dataset import MANIFEST
from clamber.data.shards import file_sha256, read_shard, shard_path
from clamber.data.spec import DatasetSpec, ShardTask
from clamber.errors import InputError

MANIFEST_FORMAT = "clamber.data-manifest/1"


def datagen_options(spec: DatasetSpec) -> dict[str, Option]:
    """The options of ``clamber datagen KIND``: the driver's, then the kind's own."""
    driver = {
        "n": Option(spec.default_n, int, gt=0, help="samples in all"),
        "shards": Option(0, int, ge=0, help=f"number of shards (0: one per {spec.shard_size} samples)"),
        "out": Option(f"data/{spec.kind}", str, help="data folder (shared by every worker)"),
        "seed": Option(0, int, ge=0, help="shard i is made from SeedSequence([seed, i])"),
        "workers": Option(0, int, ge=0, help="local processes (0: every core); Ray: local runtime's CPUs"),
        "backend": Option("joblib", str, choices=BACKENDS, help="joblib (local cores), ray or slurm"),
        "range": Option("", str, help="START:STOP: make only shards START..STOP-1"),
        "address": Option(None, str, help="Ray: cluster address (auto or HOST:PORT); none: a local runtime"),
        "partition": Option(None, str, help="Slurm: partition"),
        "time_min": Option(60, int, gt=0, help="Slurm: time limit per array task (minutes)"),
        "cpus_per_task": Option(1, int, gt=0, help="Slurm: cores (and shards) per array task"),
        "mem_gb": Option(None, float, gt=0, help="Slurm: memory per array task (GB)"),
        "jobs": Option(8, int, gt=0, help="Slurm: array tasks running at once"),
        "dry_run": Option(False, bool, help="show the shards to make (Slurm: the sbatch script), make none"),
    }
    clash = sorted(set(driver) & set(spec.options))
    if clash:
        raise ValueError(f"dataset {spec.kind!r}: options {clash} are the driver's")
    return {**driver, **spec.options}


def shard_sizes(n: int, shards: int) -> list[int]:
    """``n`` samples over ``shards`` shards, the first ``n % shards`` one larger."""
    return [n // shards + (1 if i < n % shards else 0) for i in range(shards)]


def versions(backend: str, provider: str = "") -> dict[str, str]:
    """Versions of Python, NumPy, clamber, the kind's distribution and the backend's library."""
    found = {"python": platform.python_version(), "numpy": np.__version__}
    names = ["clamber", *([provider] if provider else []),
             {"joblib": "joblib", "ray": "ray", "slurm": "submitit"}[backend]]
    for name in names:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def _write_json(path: Path, document: Mapping[str, Any]) -> None:
    temporary = path.with_name(f".{path.name}.{os.getpid()}")
    temporary.write_text(json.dumps(document, indent=1, sort_keys=True) + "\n")
    os.replace(temporary, path)


def _manifest(out: Path, identity: dict[str, Any], spec: DatasetSpec) -> dict[str, Any]:
    """The folder's manifest: a fresh one, or the existing one when it was made with the same identity.

    Options the existing manifest lacks count as their defaults (:meth:`DatasetSpec.with_defaults`).
    """
    path = out / MANIFEST
    if not path.exists():
        return {"manifest": MANIFEST_FORMAT, **identity, "shards_made": {}}
    try:
        previous = json.loads(path.read_text())
    except json.JSONDecodeError:
        raise InputError(f"{path}: not valid JSON; remove it to start afresh") from None
    recorded = {**previous, "options": spec.with_defaults(previous.get("options", {}))}
    changed = sorted(key for key in identity if recorded.get(key) != identity[key])
    if changed:
        raise InputError(f"{path}: made with other settings ({', '.join(changed)}); "
                         f"use another out= or the same settings to resume")
    previous.setdefault("shards_made", {})
    return previous


def _range(text: str, shards: int) -> tuple[int, int]:
    if not text:
        return 0, shards
    try:
        start, stop = (int(v) for v in text.split(":"))
    except ValueError:
        raise InputError(f"range={text!r} is not START:STOP") from None
    if not 0 <= start < stop:
        raise InputError(f"range={text!r}: need 0 <= START < STOP")
    return start, min(shards, stop)


class Progress:
    """One stderr line per event, prefixed ``clamber: datagen KIND:``."""

    def __init__(self, kind: str, total: int) -> None:
        self.prefix, self.total, self.done, self.started = f"clamber: datagen {kind}:", total, 0, time.perf_counter()

    def say(self, text: str) -> None:
        print(f"{self.prefix} {text}", file=sys.stderr, flush=True)

    def shard(self, summary: Mapping[str, Any]) -> None:
        self.done += 1
        note = f", {summary['note']}" if summary.get("note") else ""
        self.say(f"shard {summary['index']} done ({self.done}/{self.total}): {summary['size']} samples{note}, "
                 f"{summary['seconds']:.1f} s, {time.perf_counter() - self.started:.0f} s elapsed")


def generate(spec: DatasetSpec, options: Mapping[str, Any], provider: str = "") -> dict[str, Any]:
    """Make the missing shards of a data folder; return its manifest (also written as ``manifest.json``).

    Parameters
    ----------
    spec
        The data kind.
    options
        Every option of :func:`datagen_options` (as ``parse_arguments`` returns them).
    provider
        The distribution that registered the kind (its version goes into the manifest).
    """
    n, seed, backend = int(options["n"]), int(options["seed"]), str(options["backend"])
    shards = int(options["shards"]) or max(1, math.ceil(n / spec.shard_size))
    if shards > n:
        raise InputError(f"datagen {spec.kind}: need shards <= n, got n={n}, shards={shards}")
    workers = int(options["workers"]) or os.cpu_count() or 1
    kind_options = {key: options[key] for key in spec.options}
    settings = spec.settings(kind_options) if spec.settings is not None else {}
    identity = json.loads(json.dumps({"kind": spec.kind, "format": spec.format, "n": n, "shards": shards,
                                      "seed": seed, "options": kind_options, "settings": settings}))
    fingerprint = hashlib.sha256(json.dumps(identity["settings"], sort_keys=True).encode()).hexdigest()
    out = Path(str(options["out"]))
    out.mkdir(parents=True, exist_ok=True)
    manifest = _manifest(out, identity, spec)
    start, stop = _range(str(options["range"]), shards)
    sizes = shard_sizes(n, shards)
    progress = Progress(spec.kind, 0)
    tasks = []
    for index in range(start, stop):
        task = ShardTask(spec.kind, index, seed, sizes[index], kind_options)
        problem = _check_existing(out, spec, task, fingerprint, manifest["shards_made"].get(str(index)))
        if problem == "":
            continue
        if problem is not None:
            progress.say(f"corrupt shard, made again: {problem}")
        manifest["shards_made"].pop(str(index), None)
        tasks.append(task)
    progress.total = len(tasks)
    # the backend is reached before anything is printed: an unreachable cluster is one line, exit 2
    executor = slurm_executor(out, spec.kind, options) if backend == "slurm" and tasks else None
    own_ray = (connect_ray(options["address"], int(options["workers"]))
               if backend == "ray" and tasks and not options["dry_run"] else False)
    try:
        progress.say(f"{len(tasks)} of {stop - start} shards to make ({sum(t.size for t in tasks)} samples, "
                     f"backend {backend}) -> {out}")
        if options["dry_run"]:
            if executor is not None:
                print(sbatch_script(executor, len(slurm_chunks(tasks, int(options["cpus_per_task"])))))
            return manifest
        manifest.update(backend=backend, versions=versions(backend, provider))
        _write_json(out / MANIFEST, manifest)
        for summary in _run(spec, tasks, out, fingerprint, backend, workers, executor):
            entry = {key: summary[key] for key in ("file", "size", "bytes", "sha256", "seconds")}
            manifest["shards_made"][str(summary["index"])] = {**entry, "backend": backend,
                                                              "made": datetime.now(timezone.utc).isoformat()}
            _write_json(out / MANIFEST, manifest)
            progress.shard(summary)
    finally:
        if own_ray:
            import ray

            ray.shutdown()
    _adopt_others(out, spec, manifest, sizes, seed, kind_options, fingerprint, (start, stop))
    manifest["complete"] = len(manifest["shards_made"]) == shards
    _write_json(out / MANIFEST, manifest)
    return manifest


def _run(spec: DatasetSpec, tasks: list[ShardTask], out: Path, fingerprint: str, backend: str, workers: int,
         executor: Any) -> Iterator[dict[str, Any]]:
    if not tasks:
        return iter(())
    if backend == "ray":
        return run_ray(spec.make_shard, tasks, out, spec.format, fingerprint)
    if backend == "slurm":
        return run_slurm(executor, spec.make_shard, tasks, out, spec.format, fingerprint, spec.kind)
    return run_joblib(spec.make_shard, tasks, out, spec.format, fingerprint, workers)


def _check_existing(out: Path, spec: DatasetSpec, task: ShardTask, fingerprint: str,
                    entry: Mapping[str, Any] | None) -> str | None:
    """``None``: no shard file; ``""``: a finished valid shard; else why the file is corrupt."""
    path = shard_path(out, task.index)
    if not path.exists():
        return None
    expect = {"index": task.index, "seed": task.seed, "size": task.size,
              "options": json.loads(json.dumps(dict(task.options))), "settings_sha256": fingerprint}
    try:
        read_shard(path, spec, expect)
    except ValueError as exc:
        return str(exc)
    if entry is not None and entry.get("sha256") != file_sha256(path):
        return f"{path}: SHA-256 differs from the manifest's"
    return ""


def _adopt_others(out: Path, spec: DatasetSpec, manifest: dict[str, Any], sizes: list[int], seed: int,
                  kind_options: Mapping[str, Any], fingerprint: str, mine: tuple[int, int]) -> None:
    """Record valid shards outside this run's ``range=`` (made by other nodes) that the manifest lacks."""
    for index, size in enumerate(sizes):
        if mine[0] <= index < mine[1] or str(index) in manifest["shards_made"]:
            continue
        task = ShardTask(spec.kind, index, seed, size, kind_options)
        if _check_existing(out, spec, task, fingerprint, None) == "":
            path = shard_path(out, index)
            _, record = read_shard(path, spec)
            manifest["shards_made"][str(index)] = {"file": path.name, "size": size, "bytes": path.stat().st_size,
                                                   "sha256": file_sha256(path), "seconds": record["seconds"],
                                                   "backend": None, "made": None}


__all__ = ["MANIFEST_FORMAT", "datagen_options", "generate", "shard_sizes", "versions"]
