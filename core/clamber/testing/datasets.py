"""The data-kind contract (:class:`clamber.data.DatasetSpec`), checked, and a small kind to check the driver with.

A plugin that registers a data kind can run, in its own tests::

    from clamber.testing import check_dataset_spec
    def test_my_kind():
        check_dataset_spec(MY_KIND, size=4)

:data:`SUPPORT_POINTS` is a real, tiny kind (points labelled inside or
outside a square support region, the inclusion test of a support polygon)
that the core's own driver tests run on every backend without a plugin.
"""
from __future__ import annotations

import json
import pickle
import tempfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from clamber.app.arguments import Option
from clamber.data import Dataset, DatasetSpec, Shard, ShardTask, read_shard, shard_path, write_shard
from clamber.data.shards import shard_record


def make_support_points(task: ShardTask) -> Shard:
    """``task.size`` uniform points in [-1, 1]² and whether each lies in the square of half-width ``half_width``."""
    points = task.rng().uniform(-1.0, 1.0, size=(task.size, 2))
    inside = np.all(np.abs(points) <= float(task.options["half_width"]), axis=1)
    return Shard({"points": points, "inside": inside.astype(np.int8)}, {"inside": int(inside.sum())},
                 note=f"{int(inside.sum())} inside")


def _check_support_points(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any],
                          options: Mapping[str, Any]) -> None:
    points, inside = arrays.get("points"), arrays.get("inside")
    if points is None or inside is None or points.ndim != 2 or points.shape[1] != 2 or len(inside) != len(points):
        raise ValueError("arrays points (k, 2) and inside (k,) missing or of the wrong shape")


def _train_support_points(dataset: Dataset, options: Mapping[str, Any]) -> int:
    """Estimate the inside share (the square's area over 4) and write it to ``out``."""
    inside = dataset.concatenate(["inside"])["inside"]
    out = Path(str(options["out"]))
    out.mkdir(parents=True, exist_ok=True)
    (out / "share.json").write_text(json.dumps({"share": float(inside.mean()), "samples": int(len(inside)),
                                                "dataset_sha256": dataset.sha256}) + "\n")
    return 0


SUPPORT_POINTS = DatasetSpec(
    kind="support_points", format="clamber.support-points/1",
    description="points labelled inside or outside a square support region (the driver's own test kind)",
    make_shard=make_support_points, options={"half_width": Option(0.5, float, gt=0, le=1)},
    check_shard=_check_support_points, train=_train_support_points,
    train_options={"out": Option("models/support_points", str)}, default_n=100, shard_size=10)


def check_dataset_spec(spec: DatasetSpec, size: int = 4, options: Mapping[str, Any] | None = None) -> None:
    """Assert that ``spec`` keeps the data-kind contract (docs/data.md).

    ``make_shard`` is importable by name (workers pickle it by reference), a
    shard is a pure function of its task (the same arrays bit for bit when
    made twice; another index gives other arrays), its arrays are numeric
    NumPy arrays, its meta is JSON, and it survives the
    core's write and read (``check_shard`` accepts it).
    """
    values = {key: option.default for key, option in spec.options.items()}
    values.update(options or {})
    pickled = pickle.loads(pickle.dumps(spec.make_shard))
    assert pickled is spec.make_shard, "make_shard must be a module-level function (workers import it by name)"
    task = ShardTask(spec.kind, 0, 7, size, values)
    first, second = spec.make_shard(task), spec.make_shard(task)
    assert isinstance(first, Shard) and first.arrays, "make_shard must return a Shard with named arrays"
    assert first.arrays.keys() == second.arrays.keys(), "the same task must give the same array names"
    for name, value in first.arrays.items():
        assert isinstance(value, np.ndarray) and not value.dtype.hasobject, f"array {name!r} is not numeric"
        assert np.array_equal(value, second.arrays[name], equal_nan=True), \
            f"array {name!r} differs between two runs of the same task: a shard must be a pure function of its task"
    json.dumps(first.meta)
    other = spec.make_shard(ShardTask(spec.kind, 1, 7, size, values))
    assert any(not np.array_equal(first.arrays[k], other.arrays.get(k)) for k in first.arrays), \
        "shard 1 equals shard 0: use task.rng(), not a fixed seed"
    with tempfile.TemporaryDirectory() as folder:
        path = shard_path(Path(folder), 0)
        write_shard(path, first, shard_record(spec.format, task, "", 0.0, first.meta))
        arrays, record = read_shard(path, spec)
    assert all(np.array_equal(arrays[k], first.arrays[k], equal_nan=True) for k in first.arrays)
    assert record["meta"] == json.loads(json.dumps(first.meta))


__all__ = ["SUPPORT_POINTS", "check_dataset_spec", "make_support_points"]
