"""Where shards are made: joblib on local cores, Ray tasks, or a Slurm job array through submitit.

Every backend runs the same :func:`make_one` on the same :class:`ShardTask`,
so a shard is the same bit for bit whichever backend made it. joblib and
Slurm workers write their shards into the (shared) data folder themselves;
Ray tasks return the arrays through Ray's object store and the driver
writes them, so a Ray cluster needs no shared file system. Each backend
yields one summary per finished shard, as it finishes (progress).

Ray and submitit are optional extras (``pip install 'clamber[ray]'``,
``'clamber[slurm]'``), imported only by their backend.
"""
from __future__ import annotations

import os
import socket
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from clamber.data.shards import shard_path, shard_record, write_shard
from clamber.data.spec import Shard, ShardTask
from clamber.errors import InputError

BACKENDS = ("joblib", "ray", "slurm")
Maker = Callable[[ShardTask], Shard]


def make_one(make_shard: Maker, task: ShardTask) -> tuple[Shard, float]:
    """Make one shard; return it and the seconds it took."""
    started = time.perf_counter()
    shard = make_shard(task)
    if not isinstance(shard, Shard):
        raise TypeError(f"{task.kind} make_shard returned {type(shard).__name__}, not a clamber.data.Shard")
    return shard, time.perf_counter() - started


def store(out: Path, task: ShardTask, shard: Shard, seconds: float, format: str, fingerprint: str) -> dict[str, Any]:
    """Write a made shard into ``out``; its summary for the manifest and the progress line."""
    written = write_shard(shard_path(out, task.index), shard,
                          shard_record(format, task, fingerprint, seconds, shard.meta))
    return {"index": task.index, "size": task.size, "seconds": seconds, "note": shard.note, **written}


def make_and_store(make_shard: Maker, task: ShardTask, out: str, format: str, fingerprint: str) -> dict[str, Any]:
    """A joblib / Slurm worker's job: make one shard and write it into ``out``."""
    shard, seconds = make_one(make_shard, task)
    return store(Path(out), task, shard, seconds, format, fingerprint)


def _missing(extra: str, module: str) -> InputError:
    return InputError(f"backend={extra} needs the {module!r} package: "
                      f"pip install 'clamber[{extra}]'")


# --- joblib -------------------------------------------------------------------------------------


def run_joblib(make_shard: Maker, tasks: Sequence[ShardTask], out: Path, format: str, fingerprint: str,
               workers: int) -> Iterator[dict[str, Any]]:
    """Local cores: in this process for ``workers=1``, else joblib's loky processes (unordered)."""
    if workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            yield make_and_store(make_shard, task, str(out), format, fingerprint)
        return
    from joblib import Parallel, delayed

    yield from Parallel(n_jobs=min(workers, len(tasks)), return_as="generator_unordered")(
        delayed(make_and_store)(make_shard, task, str(out), format, fingerprint) for task in tasks)


# --- Ray ----------------------------------------------------------------------------------------


def _probe(address: str, timeout: float = 3.0) -> None:
    """Refuse an unreachable ``host:port`` at once (Ray itself retries for a minute, then a traceback)."""
    target = address.split("://", 1)[-1]
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise InputError(f"backend=ray: address={address!r} is not HOST:PORT (or 'auto')")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise InputError(f"backend=ray: no Ray cluster reachable at address={address!r} "
                         f"({exc.strerror or type(exc).__name__}); start one with `ray start --head` "
                         f"or leave address= (and RAY_ADDRESS) unset for a local Ray runtime") from None


def connect_ray(address: str | None, workers: int) -> bool:
    """Connect to the Ray cluster at ``address`` or start a local runtime; True when this call started Ray.

    ``address=None`` (and no ``RAY_ADDRESS`` in the environment):
    ``ray.init(num_cpus=workers)``, a local runtime for this command only.
    ``address='auto'`` or ``HOST:PORT``: an existing cluster (``ray start
    --head``); unreachable is an :class:`InputError`.
    """
    address = address or os.environ.get("RAY_ADDRESS") or None
    try:
        import ray
    except ImportError:
        raise _missing("ray", "ray") from None
    if ray.is_initialized():
        return False
    if address is not None and address != "auto":
        _probe(address)
    try:
        if address is None:
            # "local": a new runtime even when a `ray start` cluster runs on this machine
            ray.init(address="local", num_cpus=workers or None, include_dashboard=False, log_to_driver=False,
                     logging_level="WARNING")
        else:
            ray.init(address=address, log_to_driver=False, logging_level="WARNING")
    except ConnectionError as exc:  # also ray.exceptions.AuthenticationError
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"backend=ray: cannot connect to address={address!r}: {first}") from None
    return True


def run_ray(make_shard: Maker, tasks: Sequence[ShardTask], out: Path, format: str,
            fingerprint: str) -> Iterator[dict[str, Any]]:
    """One Ray task per shard (``ray.remote``), collected with ``ray.wait`` as they finish.

    Ray must be connected (:func:`connect_ray`).
    """
    import ray

    remote = ray.remote(num_cpus=1)(make_one)
    pending = {remote.remote(make_shard, task): task for task in tasks}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        task = pending.pop(ready[0])
        shard, seconds = ray.get(ready[0])
        yield store(out, task, shard, seconds, format, fingerprint)


# --- Slurm (submitit) ---------------------------------------------------------------------------


def make_range(make_shard: Maker, tasks: Sequence[ShardTask], out: str, format: str, fingerprint: str,
               workers: int) -> list[dict[str, Any]]:
    """One Slurm array task: its shards, on its ``cpus_per_task`` cores."""
    return list(run_joblib(make_shard, tasks, Path(out), format, fingerprint, workers))


def slurm_executor(out: Path, kind: str, options: Mapping[str, Any]) -> Any:
    """The submitit executor for ``backend=slurm`` (nothing is submitted here).

    ``options``: ``partition``, ``time_min``, ``cpus_per_task`` (also the shards
    per array task), ``mem_gb``, ``jobs`` (array tasks running at once). Job
    files and logs go to ``out/.slurm``.
    """
    try:
        import submitit
    except ImportError:
        raise _missing("slurm", "submitit") from None
    try:
        executor = submitit.SlurmExecutor(folder=str(Path(out) / ".slurm" / "%j"))
    except RuntimeError as exc:  # no srun: not a Slurm login node
        raise InputError(f"backend=slurm: {exc}") from None
    parameters: dict[str, Any] = {"job_name": f"clamber-datagen-{kind}", "time": int(options["time_min"]),
                                  "cpus_per_task": int(options["cpus_per_task"]),
                                  "array_parallelism": int(options["jobs"])}
    if options.get("partition"):
        parameters["partition"] = str(options["partition"])
    if options.get("mem_gb"):
        parameters["mem"] = f"{int(float(options['mem_gb']) * 1024)}MB"
    executor.update_parameters(**parameters)
    return executor


def slurm_chunks(tasks: Sequence[ShardTask], per_task: int) -> list[list[ShardTask]]:
    """The shards of each array task: ``per_task`` consecutive shards (its ``cpus_per_task`` make them at once)."""
    return [list(tasks[start:start + per_task]) for start in range(0, len(tasks), max(1, per_task))]


def sbatch_script(executor: Any, array_size: int) -> str:
    """The sbatch file submitit submits for an array of ``array_size`` tasks (for ``dry_run=true``)."""
    from submitit.slurm.slurm import _make_sbatch_string  # the text submitit's map_array writes

    return _make_sbatch_string(command=executor._submitit_command_str, folder=executor.folder,
                               map_count=array_size, **executor.parameters)


def run_slurm(executor: Any, make_shard: Maker, tasks: Sequence[ShardTask], out: Path, format: str,
              fingerprint: str, kind: str, poll_s: float = 10.0) -> Iterator[dict[str, Any]]:
    """Submit one array job (a task per chunk of shards) and yield the shards of each task as it ends.

    ``executor``: :func:`slurm_executor`'s; each array task makes ``cpus_per_task`` shards at once.
    """
    cpus = int(executor.parameters["cpus_per_task"])
    chunks = slurm_chunks(tasks, cpus)
    jobs = executor.map_array(make_range, [make_shard] * len(chunks), chunks, [str(out)] * len(chunks),
                              [format] * len(chunks), [fingerprint] * len(chunks), [cpus] * len(chunks))
    print(f"clamber: datagen {kind}: submitted Slurm array {jobs[0].job_id.split('_')[0]} "
          f"({len(jobs)} tasks, logs in {Path(out) / '.slurm'})", file=sys.stderr, flush=True)
    waiting = list(jobs)
    while waiting:
        finished = [job for job in waiting if job.done()]
        for job in finished:
            waiting.remove(job)
            yield from job.result()  # a failed task raises submitit's UncompletedJobError with its log
        if waiting and not finished:
            time.sleep(poll_s)


__all__ = ["BACKENDS", "connect_ray", "make_and_store", "make_one", "run_joblib", "run_ray", "run_slurm",
           "sbatch_script", "slurm_chunks", "slurm_executor", "store"]
