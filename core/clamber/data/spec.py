"""What a plugin declares to have its data made and trained by the core driver (``clamber datagen/train KIND``).

A plugin registers one :class:`DatasetSpec` per kind through the
``clamber_datasets`` hook. The spec holds only the domain part: how to make
one shard (a pure function of a :class:`ShardTask`), the kind's own options,
how to check a shard it reads back, and how to train from a finished data
folder. Sharding, seeding, resume, corrupt-shard detection, progress, the
manifest and the backends (joblib, Ray, Slurm) are the core's
(:mod:`clamber.data.driver`); docs/data.md states the contract.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from clamber.app.arguments import Option

if TYPE_CHECKING:
    from clamber.data.dataset import Dataset


@dataclass(frozen=True)
class ShardTask:
    """Everything one shard is made from; the shard must be a pure function of it.

    Attributes
    ----------
    kind
        The data kind (``dynamics``).
    index
        The shard's index, ``0 <= index < shards``.
    seed
        The run's seed (``seed=``); the shard's own stream is :meth:`rng`.
    size
        Samples this shard holds (``n`` split as evenly as possible over the shards).
    options
        The kind's own options (its :attr:`DatasetSpec.options`, checked), e.g. ``robot``.
    """

    kind: str
    index: int
    seed: int
    size: int
    options: Mapping[str, Any]

    def rng(self) -> np.random.Generator:
        """The shard's random stream: ``SeedSequence([seed, index])``, the same on any worker or machine."""
        return np.random.default_rng(np.random.SeedSequence([int(self.seed), int(self.index)]))


@dataclass
class Shard:
    """What :attr:`DatasetSpec.make_shard` returns: named arrays of any shapes and per-shard metadata.

    Attributes
    ----------
    arrays
        Named NumPy arrays (numeric or boolean; no objects), stored as one ``.npz``.
    meta
        JSON-serialisable per-shard metadata (counts, solver settings); stored with the arrays.
    note
        A short phrase for the progress line (``"8 feasible"``); not stored.
    """

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)
    note: str = ""


@dataclass(frozen=True)
class DatasetSpec:
    """A data kind: its shard maker, options, shard check and trainer.

    Attributes
    ----------
    kind
        The name users type (``clamber datagen dynamics``).
    format
        The data format version written in every shard and the manifest
        (``clamber.dynamics-data/2``); shards of another format are corrupt for this kind.
    description
        One line for ``clamber datagen`` with no kind.
    make_shard
        ``make_shard(task) -> Shard``: a module-level function (workers import it by name),
        deterministic for a task: the same arrays bit for bit on any backend.
    options
        The kind's own ``key=value`` options (besides the driver's ``n``, ``shards``, ``seed``, …);
        they define the data: a resume with other values is refused.
    settings
        ``settings(options) -> dict``: fixed settings that also define the data (solver
        tolerances, sampler ranges), recorded in the manifest; called once in the driver
        process, so it is also where bad option values (an unknown robot) raise ``InputError``.
    check_shard
        ``check_shard(arrays, meta, options)``: raise ``ValueError`` naming what is wrong when a
        shard read back lacks an array or has one of the wrong shape.
    train
        ``train(dataset, options) -> exit status`` for ``clamber train KIND``; ``None`` when the kind
        is not trained by the core.
    train_options
        The trainer's own ``key=value`` options (besides ``data=``).
    default_n, shard_size
        ``n`` when not given, and the samples per shard when ``shards=`` is not given.
    """

    kind: str
    format: str
    description: str
    make_shard: Callable[[ShardTask], Shard]
    options: Mapping[str, Option] = field(default_factory=dict)
    settings: Callable[[Mapping[str, Any]], dict[str, Any]] | None = None
    check_shard: Callable[[Mapping[str, np.ndarray], Mapping[str, Any], Mapping[str, Any]], None] | None = None
    train: Callable[["Dataset", Mapping[str, Any]], int] | None = None
    train_options: Mapping[str, Option] = field(default_factory=dict)
    default_n: int = 1000
    shard_size: int = 250

    def __post_init__(self) -> None:
        if not self.kind.isidentifier():
            raise ValueError(f"dataset kind {self.kind!r} must be an identifier")
        if not callable(self.make_shard) or self.default_n <= 0 or self.shard_size <= 0:
            raise ValueError(f"dataset {self.kind!r}: make_shard must be callable, default_n and shard_size > 0")

    def with_defaults(self, recorded: Mapping[str, Any]) -> dict[str, Any]:
        """Recorded kind options with every declared option they lack set to its default.

        A kind that gains an option (its default reproducing the old data) keeps
        the folders made before it resumable and trainable: their manifests and
        shards lack the key, and mean the default.
        """
        return {**{key: option.default for key, option in self.options.items()}, **recorded}


__all__ = ["DatasetSpec", "Shard", "ShardTask"]
