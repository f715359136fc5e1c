"""The data-generation and training driver shared by every chapter (``clamber datagen/train KIND``).

A plugin registers a :class:`DatasetSpec` per data kind through the
``clamber_datasets`` hook; the core shards, seeds, resumes, detects corrupt
shards, reports progress, writes the manifest and runs the shards on joblib,
Ray or Slurm (:mod:`clamber.data.driver`, :mod:`clamber.data.backends`).
A trainer reads the finished folder as a :class:`Dataset`. See docs/data.md.
"""
from clamber.data.dataset import Dataset, open_dataset
from clamber.data.driver import datagen_options, generate
from clamber.data.shards import read_shard, shard_path, write_shard
from clamber.data.spec import DatasetSpec, Shard, ShardTask

__all__ = ["Dataset", "DatasetSpec", "Shard", "ShardTask", "datagen_options", "generate", "open_dataset",
           "read_shard", "shard_path", "write_shard"]
