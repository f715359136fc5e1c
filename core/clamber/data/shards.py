"""Shard files: one ``shard_NNNNN.npz`` per shard, written atomically, checked when read back.

A shard file holds the spec's named arrays and one JSON record ``__shard__``:
the data format, kind, index, seed, size, the kind's options and settings
fingerprint, the seconds it took and the spec's own ``meta``. A file that
cannot be read, lacks the record, or whose record or arrays disagree with
what the driver expects is *corrupt*: :func:`read_shard` raises
``ValueError`` naming the file and the problem.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from clamber.data.spec import DatasetSpec, Shard, ShardTask

RECORD = "__shard__"


def shard_path(out: Path, index: int) -> Path:
    """The file of shard ``index`` in the data folder ``out``."""
    return Path(out) / f"shard_{index:05d}.npz"


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes (recorded in the manifest)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def shard_record(format: str, task: ShardTask, fingerprint: str, seconds: float,
                 meta: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON record stored in a shard (see the module docstring)."""
    return {"format": format, "kind": task.kind, "index": task.index, "seed": task.seed, "size": task.size,
            "options": dict(task.options), "settings_sha256": fingerprint, "seconds": seconds, "meta": dict(meta)}


def write_shard(path: Path, shard: Shard, record: Mapping[str, Any]) -> dict[str, Any]:
    """Atomically write one shard (temporary file + rename); return its file name, bytes and SHA-256."""
    if RECORD in shard.arrays:
        raise ValueError(f"shard array name {RECORD!r} is reserved")
    for name, value in shard.arrays.items():
        if not isinstance(value, np.ndarray) or value.dtype.hasobject:
            raise TypeError(f"shard array {name!r} must be a numeric NumPy array, got {type(value).__name__}")
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".npz", dir=path.parent)
    os.close(handle)
    try:
        np.savez_compressed(temporary, **{RECORD: np.array(json.dumps(record, sort_keys=True))}, **shard.arrays)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return {"file": path.name, "bytes": path.stat().st_size, "sha256": file_sha256(path)}


def read_shard(path: Path, spec: DatasetSpec,
               expect: Mapping[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """One shard's arrays and record; ``ValueError`` naming the file and the problem when it is corrupt.

    Parameters
    ----------
    path
        The shard file.
    spec
        Its kind: the record's format and kind must be the spec's, and the spec's
        ``check_shard`` must accept the arrays.
    expect
        Record fields that must match (``index``, ``seed``, ``size``, ``options``,
        ``settings_sha256``) — the driver's, when it decides whether to make a shard again.
        A declared option the record lacks counts as its default
        (:meth:`~clamber.data.spec.DatasetSpec.with_defaults`).
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{path}: unreadable ({type(exc).__name__}: {exc})") from None
    try:
        record = json.loads(str(arrays.pop(RECORD)))
    except (KeyError, json.JSONDecodeError):
        raise ValueError(f"{path}: no valid {RECORD} record") from None
    if record.get("format") != spec.format or record.get("kind") != spec.kind:
        raise ValueError(f"{path}: {record.get('kind')!r} data of format {record.get('format')!r}, "
                         f"expected {spec.kind!r} data of format {spec.format!r}")
    record["options"] = spec.with_defaults(record.get("options", {}))
    for key, value in (expect or {}).items():
        if record.get(key) != value:
            raise ValueError(f"{path}: {key} is {record.get(key)!r}, expected {value!r}")
    if spec.check_shard is not None:
        try:
            spec.check_shard(arrays, record.get("meta", {}), record.get("options", {}))
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    return arrays, record


__all__ = ["RECORD", "file_sha256", "read_shard", "shard_path", "shard_record", "write_shard"]
