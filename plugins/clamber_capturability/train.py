"""``clamber train capturability``: the four Fig. 7.3 classifiers from capturability data folders (§7.6).

The rows of ``data=`` and of every ``more=`` folder (e.g. a ``networks=[0,1]``
run, :mod:`clamber_capturability.datagen`) are joined per capture option;
``metadata.json`` records each folder (path, SHA-256, run seed, shards read,
rows per option, labelling seconds). Per capture option: the rows are shuffled and split into training and
validation (``validation=0.2``, as the released code); the training rows get
their ±2π duplicates (:func:`~clamber_capturability.features.duplicate_wrapped`);
the inputs are z-scored with the training rows' mean and deviation; the loss
is binary cross-entropy with the classes balanced (each class weighs half);
Adam (``lr``; AdamW with ``weight_decay`` > 0; constant or, with
``schedule=cosine``, annealed to 0) for ``epochs`` epochs, keeping the weights
of the epoch with the best balanced validation accuracy. The seed's code used RMSprop at 5·10⁻⁵
for 300 epochs on 10⁵ samples; with a few 10⁴ samples and a few minutes of
CPU, Adam at 10⁻³ reaches its plateau in tens of epochs.

Metrics (``metrics.json``, also in ``metadata.json``): on a **balanced**
held-out set (the ``test=`` folders joined, made with ``split=test`` from the
reserved seeds, :data:`~clamber_capturability.datagen.TEST_SEEDS`: the first
as many capturable as non-capturable rows per option, at most ``balanced=``
each) precision,
recall, accuracy, the majority-class baseline and the share of non-capturable
states caught (specificity), plus the same on the held-out rows as drawn
(unbalanced) and on the validation split.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch

from clamber.errors import InputError
from clamber.interfaces.capturability_model import CaptureOption

from clamber_capturability.features import DIMENSIONS, duplicate_wrapped
from clamber_capturability.networks import CaptureNetwork, network_file, save_network

#: at most this many rows of each class per option in the balanced held-out set (``balanced=``)
BALANCED_PER_CLASS = 1000
#: the training options recorded in ``metadata.json``
TRAINING_KEYS = ("epochs", "lr", "schedule", "weight_decay", "batch", "validation", "seed", "more", "test")


def classification_metrics(predicted: np.ndarray, label: np.ndarray) -> dict[str, float]:
    """Precision, recall, accuracy, majority baseline and share of non-capturable caught (capturable = 1)."""
    predicted, label = np.asarray(predicted, dtype=bool), np.asarray(label, dtype=bool)
    tp, fp = int(np.sum(predicted & label)), int(np.sum(predicted & ~label))
    tn, fn = int(np.sum(~predicted & ~label)), int(np.sum(~predicted & label))
    n = max(len(label), 1)
    return {"n": int(len(label)), "capturable": int(label.sum()),
            "precision": tp / max(tp + fp, 1), "recall": tp / max(tp + fn, 1), "accuracy": (tp + tn) / n,
            "majority_baseline": max(int(label.sum()), int((~label).sum())) / n,
            "non_capturable_caught": tn / max(tn + fp, 1)}


def balanced_rows(label: np.ndarray, per_class: int = BALANCED_PER_CLASS) -> np.ndarray:
    """Indices of the first ``min(per_class, #positives, #negatives)`` rows of each class, in order."""
    label = np.asarray(label, dtype=bool)
    k = min(per_class, int(label.sum()), int((~label).sum()))
    return np.sort(np.concatenate([np.flatnonzero(label)[:k], np.flatnonzero(~label)[:k]]))


def _fit(x: np.ndarray, y: np.ndarray, x_val: np.ndarray, y_val: np.ndarray, options: Mapping[str, Any],
         generator: torch.Generator) -> tuple[CaptureNetwork, dict[str, float]]:
    x, y = duplicate_wrapped(x, y)
    std = x.std(axis=0)
    network = CaptureNetwork(x.shape[1], x.mean(axis=0), np.where(std > 1e-9, std, 1.0))
    positives = max(float(y.sum()), 1.0)
    negatives = max(float(len(y) - y.sum()), 1.0)
    weights = torch.as_tensor(np.where(y > 0, 0.5 * len(y) / positives, 0.5 * len(y) / negatives),
                              dtype=torch.float32)
    xt, yt = torch.as_tensor(x, dtype=torch.float32), torch.as_tensor(y, dtype=torch.float32)
    decay = float(options["weight_decay"])
    optimiser = (torch.optim.AdamW(network.parameters(), lr=float(options["lr"]), weight_decay=decay) if decay
                 else torch.optim.Adam(network.parameters(), lr=float(options["lr"])))
    steps = int(options["epochs"]) * -(-len(xt) // int(options["batch"]))
    schedule = (torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, steps)
                if options["schedule"] == "cosine" else None)
    loss_fn = torch.nn.BCEWithLogitsLoss(reduction="none")
    best: tuple[float, dict[str, torch.Tensor], int] = (-1.0, {}, 0)
    for epoch in range(int(options["epochs"])):
        network.train()
        order = torch.randperm(len(xt), generator=generator)
        for start in range(0, len(order), int(options["batch"])):
            batch = order[start:start + int(options["batch"])]
            optimiser.zero_grad()
            loss = (loss_fn(network(xt[batch]), yt[batch]) * weights[batch]).mean()
            loss.backward()
            optimiser.step()
            if schedule is not None:
                schedule.step()
        validation = classification_metrics(network.probability(x_val) >= 0.5, y_val)
        score = 0.5 * (validation["recall"] + validation["non_capturable_caught"])
        if score > best[0]:
            best = (score, {k: v.clone() for k, v in network.state_dict().items()}, epoch + 1)
    network.load_state_dict(best[1])
    network.eval()
    return network, {**classification_metrics(network.probability(x_val) >= 0.5, y_val),
                     "balanced_accuracy": best[0], "best_epoch": best[2]}


def _generation_seconds(manifest: Mapping[str, Any] | None) -> float | None:
    if not manifest:
        return None
    return float(sum(float(s.get("seconds", 0.0)) for s in manifest.get("shards_made", {}).values()))


def _folder_record(dataset: Any, arrays: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """How one data folder was made: path, SHA-256, run seed and options, shards read, rows per option, seconds."""
    manifest = dataset.manifest or {}
    return {"path": str(dataset.path), "sha256": dataset.sha256, "seed": manifest.get("seed"),
            "n": manifest.get("n"), "shards": manifest.get("shards"), "shards_read": len(dataset.shards),
            "options": dataset.options,
            "rows": {str(int(c)): int(len(arrays[f"y_{int(c)}"])) for c in CaptureOption},
            "generation_seconds": _generation_seconds(dataset.manifest)}


def _data_record(folders: list[tuple[Any, Mapping[str, np.ndarray]]]) -> dict[str, Any]:
    """The folders joined: rows in all and per option, generation seconds in all, and each folder's record."""
    records = [_folder_record(dataset, arrays) for dataset, arrays in folders]
    seconds = [r["generation_seconds"] for r in records]
    return {"rows": sum(sum(r["rows"].values()) for r in records),
            "rows_per_network": {str(int(c)): sum(r["rows"][str(int(c))] for r in records) for c in CaptureOption},
            "generation_seconds": None if None in seconds else float(sum(seconds)), "folders": records}


def _open_folders(paths: list[Path], spec: Any, split: str, robot: str,
                  names: list[str]) -> list[tuple[Any, dict[str, np.ndarray]]]:
    """Each folder opened and checked (robot, split) with its arrays ``names`` joined over its shards."""
    from clamber.data.dataset import open_dataset

    folders = []
    for path in paths:
        dataset = open_dataset(path, spec)
        if dataset.options.get("robot") != robot:
            raise InputError(f"train capturability: {dataset.path} holds data for robot "
                             f"{dataset.options.get('robot')!r}, not robot={robot}")
        if dataset.options.get("split") != split:
            raise InputError(f"train capturability: {dataset.path} is "
                             + ("held-out data (split=test); train on split=train" if split == "train" else
                                "not held-out data (made with split=train)"))
        folders.append((dataset, dataset.concatenate(names)))
    return folders


def _joined(folders: list[tuple[Any, Mapping[str, np.ndarray]]], name: str) -> np.ndarray:
    return np.concatenate([arrays[name] for _, arrays in folders])


def train(dataset: Any, options: Mapping[str, Any]) -> int:
    """Train the four networks of ``dataset`` (and ``more=`` folders) into ``options['out']``; exit status."""
    torch.set_num_threads(1)
    robot = str(options["robot"])
    names = [f"{p}_{int(c)}" for c in CaptureOption for p in ("x", "y")]
    train_paths = [Path(dataset.path), *(Path(str(p)) for p in options["more"])]
    folders = _open_folders(train_paths, dataset.spec, "train", robot, names)
    tests = _open_folders([Path(str(p)) for p in options["test"] if str(p)], dataset.spec, "test", robot, names)
    out = Path(str(options["out"]))
    rng = np.random.default_rng(int(options["seed"]))
    generator = torch.Generator().manual_seed(int(options["seed"]))
    torch.manual_seed(int(options["seed"]))
    metrics: dict[str, Any] = {}
    started = time.perf_counter()
    for c in CaptureOption:
        x, y = _joined(folders, f"x_{int(c)}"), _joined(folders, f"y_{int(c)}").astype(np.float64)
        if len(y) < 2 or y.min() == y.max():
            raise InputError(f"train capturability: option {int(c)} ({c.name}) needs rows of both classes "
                             f"in {', '.join(map(str, train_paths))} (has {len(y)} rows, {int(y.sum())} capturable)")
        order = rng.permutation(len(y))
        k = max(1, int(round(float(options["validation"]) * len(y))))
        val, fit = order[:k], order[k:]
        network, validation = _fit(x[fit], y[fit], x[val], y[val], options, generator)
        save_network(network, network_file(out, c))
        entry: dict[str, Any] = {"name": c.name, "inputs": DIMENSIONS[c], "train_rows": int(len(fit)),
                                 "validation_rows": int(len(val)), "capturable_share": float(y.mean()),
                                 "validation": validation}
        if tests:
            hx, hy = _joined(tests, f"x_{int(c)}"), _joined(tests, f"y_{int(c)}")
            predicted = network.probability(hx) >= 0.5
            rows = balanced_rows(hy, int(options["balanced"]))
            entry["held_out_balanced"] = classification_metrics(predicted[rows], hy[rows])
            entry["held_out_as_drawn"] = classification_metrics(predicted, hy)
        metrics[str(int(c))] = entry
        print(f"clamber: train capturability: option {int(c)} ({c.name}): {len(fit)} rows, validation accuracy "
              f"{validation['accuracy']:.3f}" + (f", held-out balanced accuracy "
                                                 f"{entry['held_out_balanced']['accuracy']:.3f}" if tests else ""),
              file=sys.stderr)
    metadata = {"format": "clamber.capturability-models/1", "robot": robot,
                "inputs": {str(int(c)): DIMENSIONS[c] for c in CaptureOption},
                "data": _data_record(folders), "test_data": _data_record(tests) if tests else None,
                "training": {k: options[k] for k in TRAINING_KEYS} |
                {"optimizer": "AdamW" if float(options["weight_decay"]) else "Adam",
                 "loss": "class-balanced binary cross-entropy", "held_out_per_class": int(options["balanced"]),
                 "seconds": time.perf_counter() - started},
                "metrics": metrics}
    out.mkdir(parents=True, exist_ok=True)
    (out / "metadata.json").write_text(json.dumps(metadata, indent=1, default=float) + "\n")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1, default=float) + "\n")
    print(f"clamber: train capturability: 4 networks -> {out}", file=sys.stderr)
    return 0


__all__ = ["BALANCED_PER_CLASS", "balanced_rows", "classification_metrics", "train"]
