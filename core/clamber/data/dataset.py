"""A finished data folder, as a trainer reads it (``clamber train KIND data=FOLDER``).

:func:`open_dataset` reads every ``shard_*.npz`` of the folder, reports each
corrupt one on stderr and leaves it out (never mixes it in), and refuses a
folder with no readable shard. The dataset's SHA-256 covers the names and
bytes of the shards used, so a trained model can record which data made it.
"""
from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from clamber.data.shards import file_sha256, read_shard
from clamber.data.spec import DatasetSpec
from clamber.errors import InputError

MANIFEST = "manifest.json"


@dataclass
class Dataset:
    """The readable shards of a data folder, in index order.

    Attributes
    ----------
    path
        The folder.
    spec
        Its kind.
    shards
        ``(arrays, record)`` per readable shard (record: see :mod:`clamber.data.shards`).
    skipped
        One message per corrupt shard left out.
    sha256
        Hash of the names and bytes of the shards used.
    manifest
        The folder's ``manifest.json`` when present and readable, else ``None``.
    """

    path: Path
    spec: DatasetSpec
    shards: list[tuple[dict[str, np.ndarray], dict[str, Any]]] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    sha256: str = ""
    manifest: dict[str, Any] | None = None

    @property
    def options(self) -> dict[str, Any]:
        """The kind's options the data was made with (those of the first readable shard)."""
        return dict(self.shards[0][1]["options"])

    def __iter__(self) -> Iterator[tuple[dict[str, np.ndarray], dict[str, Any]]]:
        return iter(self.shards)

    def concatenate(self, names: list[str]) -> dict[str, np.ndarray]:
        """The named arrays of every shard joined along their first axis."""
        return {name: np.concatenate([arrays[name] for arrays, _ in self.shards]) for name in names}


def open_dataset(path: Path, spec: DatasetSpec) -> Dataset:
    """Read the data folder ``path`` of kind ``spec`` (corrupt shards reported on stderr and skipped)."""
    path = Path(path)
    files = sorted(path.glob("shard_*.npz"))
    if not files:
        raise InputError(f"train {spec.kind}: no shard_*.npz in {path} (run `clamber datagen {spec.kind}`)")
    dataset = Dataset(path, spec)
    manifest = path / MANIFEST
    if manifest.exists():
        try:
            dataset.manifest = json.loads(manifest.read_text())
        except json.JSONDecodeError:
            print(f"clamber: train {spec.kind}: {manifest} is not valid JSON; reading the shards alone",
                  file=sys.stderr)
    digest = hashlib.sha256()
    for file in files:
        try:
            arrays, record = read_shard(file, spec)
        except ValueError as exc:
            dataset.skipped.append(str(exc))
            print(f"clamber: train {spec.kind}: skipping corrupt shard: {exc}", file=sys.stderr)
            continue
        digest.update(file.name.encode())
        digest.update(bytes.fromhex(file_sha256(file)))
        dataset.shards.append((arrays, record))
    if not dataset.shards:
        raise InputError(f"train {spec.kind}: every shard in {path} is corrupt")
    options = {json.dumps(record["options"], sort_keys=True) for _, record in dataset.shards}
    if len(options) > 1:
        raise InputError(f"train {spec.kind}: the shards in {path} were made with different options "
                         f"({', '.join(sorted(options))})")
    dataset.sha256 = digest.hexdigest()
    return dataset


__all__ = ["Dataset", "MANIFEST", "open_dataset"]
