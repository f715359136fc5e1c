"""``clamber train dynamics``: fit the Fig. 6.5 networks of every category on a ``datagen`` dataset.

Usage::

    clamber train dynamics [data=data/dynamics] [out=models/dynamics] [epochs=100] [seed=0]
                           [robot=talos] [batch=128] [test_fraction=0.1] [threads=0] [balance=true]
                           [regressors=DIR]

The core reads the data folder (:func:`clamber.data.open_dataset`: shards
that cannot be read are reported and skipped, never mixed in) and calls
:func:`train` with the options declared in :data:`clamber_dynamics.datagen.TRAIN_OPTIONS`. Per
category, a held-out test set (``test_fraction``, at most 1000 samples, as
the 1000 of §6.7.5) is kept out of training; the ±2π duplicates of §6.6 are
added to the training rows only. ``regressors=DIR`` keeps the regressors (and
input normalisation) of the models in ``DIR`` and fits only the classifiers:
the boundary data teaches where the decision is made, while the regressors
stay those fitted where the planner queries them (near-nominal CoM states). Writes ``category_<c>.pt``,
``metadata.json`` (format, robot, categories, dataset hash, settings, file
hashes, and under ``data`` how the data was made: the datagen run's seed,
sampler, split, settings, backend, versions, the shards used and the labels
per category), ``metrics.json`` (per category: held-out accuracy next to the
majority-class baseline, mean objective, MAE of objective, final CoM (mm)
and velocity (mm/s)) and ``testset.npz`` (up to 200 held-out samples per
category, whose metrics are recorded under ``stored_test`` so a test can
check that the files reproduce them). A folder of the test split (the
reserved seeds :data:`~clamber_dynamics.datagen.TEST_SEEDS`) is refused: the
fresh-seed figures are ``clamber evaluate dynamics``'s.
"""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch
from torch import nn

from clamber.data import Dataset
from clamber.errors import InputError
from clamber.model.robot import load_robot

from clamber_dynamics.categories import CATEGORIES, DESCRIPTIONS, DIMENSIONS, duplicate_near_pi
from clamber_dynamics.datagen import TEST_SEEDS
from clamber_dynamics.networks import (
    MODEL_FORMAT,
    CategoryModel,
    Mlp,
    load_models,
    output_normalisation,
    read_metadata,
    round_to_stored,
    save_category,
)

#: learning rates and dropout: the original planner's (regressor 5e-4, no dropout; classifier dropout 0.1);
#: its classifier learning rate (1e-4) is raised to 5e-4 to converge within 100 epochs on smaller datasets
CLASSIFIER_LR, CLASSIFIER_DROPOUT = 5e-4, 0.1
REGRESSOR_LR = 5e-4
STORED_TEST = 200


def category_arrays(dataset: Dataset, robot: str) -> dict[int, dict[str, np.ndarray]]:
    """The dataset's ``x``, ``feasible``, ``y`` per category, refusing data for another robot or of the test split."""
    made_for = dataset.options.get("robot")
    if made_for != robot:
        raise InputError(f"train dynamics: {dataset.path} holds data for robot {made_for!r}, not {robot!r}")
    for _, record in dataset.shards:
        if record["options"].get("split") == "test" or int(record["seed"]) in TEST_SEEDS:
            raise InputError(f"train dynamics: {dataset.path} is test data (seed={record['seed']}, reserved "
                             f"test seeds {TEST_SEEDS.start}..{TEST_SEEDS.stop - 1}); never train on it")
    return {c: {k: v for k, v in zip(("x", "feasible", "y"),
                                     dataset.concatenate([f"x_{c}", f"feasible_{c}", f"y_{c}"]).values())}
            for c in CATEGORIES}


def _batches(n: int, batch: int, rng: np.random.Generator):  # type: ignore[no-untyped-def]
    order = rng.permutation(n)
    for start in range(0, n, batch):
        yield order[start:start + batch]


def _fit(model: nn.Module, x: torch.Tensor, y: torch.Tensor, loss_fn: nn.Module, lr: float, epochs: int,
         batch: int, rng: np.random.Generator) -> None:
    optimiser = torch.optim.Adam(model.parameters(), lr=lr)
    model.train()
    for _ in range(epochs):
        for idx in _batches(len(x), batch, rng):
            index = torch.as_tensor(idx)
            optimiser.zero_grad()
            loss = loss_fn(model(x[index]), y[index])
            loss.backward()
            optimiser.step()
    model.eval()


def evaluate(model: CategoryModel, x: np.ndarray, feasible: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    """Held-out metrics: accuracy (and the majority baseline), objective/CoM/velocity MAE on feasible rows.

    The objective is heavy-tailed, so besides its MAE come its median
    absolute error and its MAE without the rows above the held-out 99th
    percentile; ``infeasible_recall`` is the share of infeasible rows the
    classifier rejects (the few it must catch in mostly feasible data).
    """
    out: dict[str, Any] = {"samples": int(len(x)), "feasible_fraction": float(feasible.mean()) if len(x) else None}
    if not len(x):
        return out
    p, pred = model.predict(x)
    out["accuracy"] = float(np.mean((p >= 0.5) == (feasible == 1)))
    out["baseline_accuracy"] = float(max(feasible.mean(), 1.0 - feasible.mean()))
    infeasible = feasible == 0
    out["infeasible_samples"] = int(infeasible.sum())
    out["infeasible_recall"] = float(np.mean(p[infeasible] < 0.5)) if infeasible.any() else None
    rows = feasible == 1
    if rows.any():
        error = np.abs(pred[rows] - y[rows])
        typical = y[rows, 0] <= np.quantile(y[rows, 0], 0.99)
        out["mean_objective"] = float(y[rows, 0].mean())
        out["median_objective"] = float(np.median(y[rows, 0]))
        out["mae_objective"] = float(error[:, 0].mean())
        out["median_ae_objective"] = float(np.median(error[:, 0]))
        out["mae_objective_below_p99"] = float(error[typical, 0].mean())
        out["mean_objective_below_p99"] = float(y[rows, 0][typical].mean())
        out["mae_com_mm"] = float(1000.0 * error[:, 1:4].mean())
        out["mae_com_velocity_mm_s"] = float(1000.0 * error[:, 4:7].mean())
        out["mean_com_error_mm"] = float(1000.0 * np.linalg.norm(pred[rows, 1:4] - y[rows, 1:4], axis=1).mean())
    return out


def train_category(c: int, x: np.ndarray, feasible: np.ndarray, y: np.ndarray, epochs: int, batch: int,
                   seed: int, balance: bool = False, keep: CategoryModel | None = None) -> CategoryModel:
    """Fit the classifier (all rows) and the regressor (feasible rows), ±2π duplicates included.

    With ``balance`` the classifier's loss weighs the feasible rows by
    ``n_infeasible / n_feasible``, so both classes weigh the same and the
    0.5 threshold aims at balanced accuracy (the floors of issue #15) rather
    than at the majority class. With ``keep`` (a trained model of the
    category) only the classifier is fitted, on ``keep``'s input
    normalisation, and ``keep``'s regressor is kept as it is.
    """
    rng = np.random.default_rng([seed, c])
    torch.manual_seed(int(rng.integers(2**31)))
    rows, copies = duplicate_near_pi(x, c)
    x_all = np.vstack([x, copies])
    f_all = np.concatenate([feasible, feasible[rows]])
    y_all = np.vstack([y, y[rows]])
    if keep is not None:
        x_mean, x_std = keep.x_mean.numpy().astype(np.float64), keep.x_std.numpy().astype(np.float64)
    else:
        x_mean = x_all.mean(axis=0) if len(x_all) else np.zeros(DIMENSIONS[c])
        x_std = np.maximum(x_all.std(axis=0), 1e-6) if len(x_all) else np.ones(DIMENSIONS[c])
    z = torch.as_tensor((x_all - x_mean) / x_std, dtype=torch.float32)
    classifier = Mlp(DIMENSIONS[c], 1, CLASSIFIER_DROPOUT)
    regressor = Mlp(DIMENSIONS[c], 7, relu_first=True)
    if len(x_all):
        n_feasible = int(f_all.sum())
        weight = (len(f_all) - n_feasible) / n_feasible if balance and 0 < n_feasible < len(f_all) else 1.0
        loss = nn.BCEWithLogitsLoss(pos_weight=torch.tensor([weight], dtype=torch.float32))
        _fit(classifier, z, torch.as_tensor(f_all, dtype=torch.float32)[:, None], loss, CLASSIFIER_LR, epochs,
             batch, rng)
    round_to_stored(classifier)
    if keep is not None:
        return CategoryModel(c, classifier, keep.regressor, x_mean, x_std, keep.y_mean.numpy(), keep.y_std.numpy())
    good = f_all == 1
    y_mean, y_std = (output_normalisation(y_all[good]) if good.any() else (np.zeros(7), np.ones(7)))
    if good.any():
        target = torch.as_tensor((y_all[good] - y_mean) / y_std, dtype=torch.float32)
        _fit(regressor, z[torch.as_tensor(np.nonzero(good)[0])], target, nn.SmoothL1Loss(), REGRESSOR_LR, epochs,
             batch, rng)
    round_to_stored(regressor)
    return CategoryModel(c, classifier, regressor, x_mean, x_std, y_mean, y_std)


def data_provenance(dataset: Dataset, data: Mapping[int, Mapping[str, np.ndarray]]) -> dict[str, Any]:
    """How the training data was made: the datagen run (manifest), the shards used, the labels per category."""
    manifest = dataset.manifest or {}
    seeds = sorted({int(record["seed"]) for _, record in dataset.shards})
    return {"kind": manifest.get("kind", "dynamics"), "format": manifest.get("format"), "n": manifest.get("n"),
            "shards": manifest.get("shards"), "shards_used": len(dataset.shards), "seeds": seeds,
            "options": dataset.options, "settings": manifest.get("settings"), "backend": manifest.get("backend"),
            "versions": manifest.get("versions"),
            "shard_seconds": float(sum(float(record.get("seconds", 0.0)) for _, record in dataset.shards)),
            "per_category": {str(c): {"samples": int(len(data[c]["feasible"])),
                                      "infeasible": int((data[c]["feasible"] == 0).sum())} for c in CATEGORIES}}


def _kept(options: Mapping[str, Any], robot: str) -> dict[str, Any] | None:
    """Where the kept regressors come from: their folder and its metadata (``data``, dataset hash)."""
    if not options["regressors"]:
        return None
    meta = read_metadata(Path(str(options["regressors"])), robot)
    return {"folder": str(options["regressors"]), "dataset_sha256": meta.get("dataset_sha256"),
            "data": meta.get("data"), "files": meta.get("files"), "epochs": meta.get("epochs")}


def train(dataset: Dataset, options: Mapping[str, Any]) -> int:
    """``clamber train dynamics ...`` on a data folder read by the core (see the module docstring)."""
    robot = load_robot(str(options["robot"]))
    epochs, batch, seed = int(options["epochs"]), int(options["batch"]), int(options["seed"])
    fraction = float(options["test_fraction"])
    if int(options["threads"]) > 0:
        torch.set_num_threads(int(options["threads"]))
    data = category_arrays(dataset, robot.name)
    kept = load_models(Path(str(options["regressors"])), robot.name) if options["regressors"] else {}
    dataset_hash, shards = dataset.sha256, len(dataset.shards)
    out = Path(str(options["out"]))
    out.mkdir(parents=True, exist_ok=True)
    metrics: dict[str, Any] = {"format": MODEL_FORMAT, "robot": robot.name, "dataset_sha256": dataset_hash,
                               "categories": {}}
    files: dict[str, str] = {}
    stored: dict[str, np.ndarray] = {}
    started = time.perf_counter()
    for c in CATEGORIES:
        x, f, y = data[c]["x"], data[c]["feasible"].astype(np.int64), data[c]["y"]
        rng = np.random.default_rng([seed, 1000 + c])
        order = rng.permutation(len(x))
        n_test = min(1000, int(math.ceil(fraction * len(x)))) if len(x) >= 10 else 0
        test, train = order[:n_test], order[n_test:]
        model = train_category(c, x[train], f[train], y[train], epochs, batch, seed, bool(options["balance"]),
                               kept.get(c))
        files[f"category_{c}.pt"] = save_category(out / f"category_{c}.pt", model, robot.name, CLASSIFIER_DROPOUT)
        keep = test[:STORED_TEST]
        stored.update({f"x_{c}": x[keep], f"feasible_{c}": f[keep], f"y_{c}": y[keep]})
        entry = {"description": DESCRIPTIONS[c], "inputs": DIMENSIONS[c], "train_samples": int(len(train)),
                 "held_out": evaluate(model, x[test], f[test], y[test]),
                 "stored_test": evaluate(model, x[keep], f[keep], y[keep])}
        metrics["categories"][str(c)] = entry
        held = entry["held_out"]
        print(f"clamber: train dynamics: category {c:2d}: {len(train)} train, {held['samples']} held out, "
              f"accuracy {held.get('accuracy', float('nan')):.3f} (baseline "
              f"{held.get('baseline_accuracy', float('nan')):.3f}), "
              f"MAE CoM {held.get('mae_com_mm', float('nan')):.1f} mm, "
              f"{time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)
    np.savez_compressed(out / "testset.npz", **stored)
    metadata = {"format": MODEL_FORMAT, "robot": robot.name, "mass": robot.mass, "categories": list(CATEGORIES),
                "inputs": {str(c): DIMENSIONS[c] for c in CATEGORIES}, "dataset_sha256": dataset_hash,
                "dataset_shards": shards, "epochs": epochs, "batch": batch, "seed": seed,
                "test_fraction": fraction, "balance": bool(options["balance"]), "classifier_lr": CLASSIFIER_LR,
                "regressor_lr": REGRESSOR_LR,
                "classifier_dropout": CLASSIFIER_DROPOUT, "hidden": [256, 256, 256], "weights": "float16",
                "files": files, "training_time_s": time.perf_counter() - started,
                "data": data_provenance(dataset, data), "regressors_kept_from": _kept(options, robot.name)}
    (out / "metadata.json").write_text(json.dumps(metadata, indent=1, sort_keys=True) + "\n")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1, sort_keys=True) + "\n")
    print(f"clamber: train dynamics: wrote {out}", file=sys.stderr)
    return 0
