"""The ``traversability`` data kind (Ch. V §5.5): Alg. 4 labels with the Alg. 5 features, and the SVR trainer.

``clamber datagen traversability [n=..] [scene=rubble_corridor] [max_expansions=200] [palm_limit=8]
[max_starts=0] [direction=-1] [mode=any] [driver options]`` — the core driver (:mod:`clamber.data`,
docs/data.md) shards, resumes, checks, reports and runs the shards on joblib, Ray or Slurm. One sample is one
environment of the seeded builtin family ``scene`` (the text's random rubble corridors), one torso window in it
(XY uniform over its foot surfaces' extent, θ ∈ {0, 30, 60}°: the released code keys windows by
θ mod 90°), one of the model's directions and one mode, uniformly (or the one ``direction`` /
``mode`` given, to make one regressor's data); its arrays:

* ``env_seed`` (n,), ``window`` (n, 3), ``direction`` (n,), ``mode`` (n,);
* ``features`` (n, 5): ``[S_f(v), S_p1, S_p2, S_p3, S_p4]`` of the window (Eq. 5.7 reads the mode's columns);
* ``combinations`` (n,) ``|Γ|`` and ``label`` (n,) ``|Γ+|`` (Alg. 4, :func:`clamber_traversability.labels.label`).

``max_starts`` > 0 tries only that many start pairs of Γ (evenly spaced) and scales the count to
``|Γ| · useful / tried``: for quick runs only; 0 (default) is Alg. 4.

``clamber train traversability data=DIR out=DIR`` fits one SVR (RBF kernel) per (direction, mode) on
the mode's Eq. 5.7 columns and writes ``regressors.pkl`` and ``metrics.json`` (held-out MAE, R²,
Spearman ρ, label distribution per regressor). The text gives no SVR settings: scikit-learn's
(C = 1, ε = 0.1, γ = ``scale``) are the default; ``C=500 epsilon=0.01 scale=true zero_cap=500`` are
the released code's (min–max scaled X and y, at most 500 zero labels per regressor).
"""
from __future__ import annotations

import functools
import json
import math
import pickle
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from clamber.app.arguments import Option
from clamber.data import DatasetSpec, Shard, ShardTask
from clamber.interfaces.segmenter import CONTACT_MODES

DATA_FORMAT = "clamber.traversability-data/1"
#: window headings of the samples (deg): the released code's 0, 30, 60 (the rest by symmetry of the grid)
HEADINGS_DEG = (0.0, 30.0, 60.0)


@functools.lru_cache(maxsize=1)
def _registry():  # type: ignore[no-untyped-def]
    """The registry PFS is composed from, built once per worker process."""
    from clamber.registry import build_registry

    return build_registry()


def _context(scene: str, env_seed: int, robot: str):  # type: ignore[no-untyped-def]
    from clamber.interfaces import PlanningContext
    from clamber.model.robot import load_robot
    from clamber.scenes import load_scene

    return PlanningContext(load_scene(scene, env_seed), load_robot(robot), env_seed, strategies=_registry())


def make_shard(task: ShardTask) -> Shard:
    """``task.size`` samples: each its own environment seed, window, direction and mode (module docstring)."""
    from clamber_traversability.contact_points import FOOT_KINDS
    from clamber_traversability.features import TraversabilityFeatures
    from clamber_traversability.labels import LabelSettings, label
    from clamber_traversability.models import FeatureTraversability

    options = task.options
    rng = task.rng()
    directions = FeatureTraversability.directions[:, :2]
    settings = LabelSettings(max_expansions=int(options["max_expansions"]), palm_limit=int(options["palm_limit"]),
                             max_starts=int(options["max_starts"]))
    rows: dict[str, list[Any]] = {k: [] for k in ("env_seed", "window", "direction", "mode", "features",
                                                   "combinations", "label")}
    for _ in range(task.size):
        env_seed = int(rng.integers(0, 2**31 - 1))
        context = _context(str(options["scene"]), env_seed, str(options["robot"]))
        feet = [s for s in context.environment.surfaces if s.kind in FOOT_KINDS]
        lo = np.min([s.vertices[:, :2].min(axis=0) for s in feet], axis=0)
        hi = np.max([s.vertices[:, :2].max(axis=0) for s in feet], axis=0)
        window = np.r_[rng.uniform(lo, hi), math.radians(float(rng.choice(HEADINGS_DEG)))]
        direction, mode = int(rng.integers(len(directions))), int(rng.integers(len(CONTACT_MODES)))
        if int(options["direction"]) >= 0:
            direction = int(options["direction"])
        if options["mode"] != "any":
            mode = CONTACT_MODES.index(str(options["mode"]))
        computed = TraversabilityFeatures(context.environment).compute(window[None, :])
        result = label(context, window, directions[direction], mode, settings)
        rows["env_seed"].append(env_seed)
        rows["window"].append(window)
        rows["direction"].append(direction)
        rows["mode"].append(mode)
        rows["features"].append(np.r_[computed.foot[0, direction], computed.palm[0]])
        rows["combinations"].append(result.total)
        rows["label"].append(result.estimate)
    arrays = {"env_seed": np.array(rows["env_seed"], dtype=np.int64),
              "window": np.array(rows["window"], dtype=float).reshape(-1, 3),
              "direction": np.array(rows["direction"], dtype=np.int64),
              "mode": np.array(rows["mode"], dtype=np.int64),
              "features": np.array(rows["features"], dtype=float).reshape(-1, 5),
              "combinations": np.array(rows["combinations"], dtype=np.int64),
              "label": np.array(rows["label"], dtype=float)}
    positive = int(np.count_nonzero(arrays["label"] > 0))
    return Shard(arrays, {"positive": positive}, f"{positive} traversable")


def check_shard(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], options: Mapping[str, Any]) -> None:
    n = len(arrays["label"])
    shapes = {"env_seed": (n,), "window": (n, 3), "direction": (n,), "mode": (n,), "features": (n, 5),
              "combinations": (n,), "label": (n,)}
    for name, shape in shapes.items():
        if name not in arrays or arrays[name].shape != shape:
            raise ValueError(f"array {name!r} missing or not of shape {shape}")
    if np.any(arrays["label"] < 0) or np.any(arrays["label"] > arrays["combinations"] + 1e-9):
        raise ValueError("labels must lie in [0, ``|Γ|``]")


#: Eq. 5.7's feature columns of each mode in the stored ``features`` (S_f, S_p1 … S_p4)
MODE_COLUMNS: tuple[tuple[int, ...], ...] = ((0,), (0, 1, 2), (0, 3, 4), (0, 1, 2, 3, 4))


def train(dataset, options: Mapping[str, Any]) -> int:  # type: ignore[no-untyped-def]
    """One SVR per (direction, mode) with held-out metrics (module docstring); exit status."""
    from scipy.stats import spearmanr
    from sklearn.metrics import mean_absolute_error, r2_score
    from sklearn.svm import SVR

    data = dataset.concatenate(["direction", "mode", "features", "label"])
    rng = np.random.default_rng(int(options["seed"]))
    out = Path(str(options["out"]))
    out.mkdir(parents=True, exist_ok=True)
    regressors: dict[str, Any] = {}
    metrics: dict[str, Any] = {}
    for direction in np.unique(data["direction"]).tolist():
        for mode in range(len(CONTACT_MODES)):
            rows = np.flatnonzero((data["direction"] == direction) & (data["mode"] == mode))
            key = f"{direction}/{CONTACT_MODES[mode]}"
            x, y = data["features"][rows][:, list(MODE_COLUMNS[mode])], data["label"][rows]
            zero = np.flatnonzero(y == 0)
            cap = int(options["zero_cap"])
            if cap and len(zero) > cap:
                keep = np.setdiff1d(np.arange(len(y)), rng.choice(zero, len(zero) - cap, replace=False))
                x, y = x[keep], y[keep]
            order = rng.permutation(len(y))
            test = order[:int(round(len(y) * float(options["test_fraction"])))]
            fit = order[len(test):]
            if len(fit) < 2:
                metrics[key] = {"samples": int(len(y)), "skipped": "fewer than 2 training samples"}
                continue
            lo_x, hi_x = x[fit].min(axis=0), x[fit].max(axis=0)
            lo_y, hi_y = float(y[fit].min()), float(y[fit].max())
            scale = bool(options["scale"])
            sx = (lambda a: (a - lo_x) / np.where(hi_x > lo_x, hi_x - lo_x, 1.0)) if scale else (lambda a: a)
            sy = (hi_y - lo_y) if scale and hi_y > lo_y else 1.0
            model = SVR(kernel="rbf", C=float(options["C"]), epsilon=float(options["epsilon"]), gamma="scale")
            model.fit(sx(x[fit]), (y[fit] - (lo_y if scale else 0.0)) / sy)
            regressors[key] = {"svr": model, "x_range": (lo_x, hi_x), "y_range": (lo_y, hi_y), "scaled": scale,
                               "columns": MODE_COLUMNS[mode]}
            entry: dict[str, Any] = {"samples": int(len(y)), "train": int(len(fit)), "test": int(len(test)),
                                     "label_quantiles": np.quantile(y, [0, 0.25, 0.5, 0.75, 1]).tolist(),
                                     "zero_share": float(np.mean(y == 0))}
            if len(test) >= 2:
                predicted = model.predict(sx(x[test])) * sy + (lo_y if scale else 0.0)
                rho = spearmanr(predicted, y[test]).statistic
                entry.update(mae=float(mean_absolute_error(y[test], predicted)),
                             r2=float(r2_score(y[test], predicted)) if np.ptp(y[test]) > 0 else None,
                             spearman=None if not np.isfinite(rho) else float(rho))
            metrics[key] = entry
    with open(out / "regressors.pkl", "wb") as handle:
        pickle.dump(regressors, handle)
    (out / "metrics.json").write_text(json.dumps({"data_sha256": dataset.sha256, "options": dict(options),
                                                  "regressors": metrics}, indent=1, default=str))
    print(f"clamber train traversability: {len(regressors)} regressors, metrics in {out / 'metrics.json'}")
    return 0


TRAVERSABILITY_DATA = DatasetSpec(
    kind="traversability", format=DATA_FORMAT,
    description="Alg. 4 traversability labels |Γ+| with the Alg. 5 features (Ch. V §5.5)",
    make_shard=make_shard,
    options={"scene": Option("rubble_corridor", str, help="seeded builtin scene family of the environments"),
             "robot": Option("talos", str, help="robot of the PFS runs"),
             "max_expansions": Option(200, int, gt=0, help="PFS expansions per start pair (Alg. 4's budget)"),
             "palm_limit": Option(8, int, ge=0, help="palm candidates per expansion (n_p,lim)"),
             "max_starts": Option(0, int, ge=0, help="start pairs tried per sample, scaled (0: all of Γ)"),
             "direction": Option(-1, int, ge=-1, le=5, help="only this direction index (-1: uniform)"),
             "mode": Option("any", str, choices=("any", *CONTACT_MODES), help="only this mode (any: uniform)")},
    check_shard=check_shard, train=train,
    train_options={"out": Option("models/traversability", str, help="folder for regressors.pkl and metrics.json"),
                   "seed": Option(0, int, ge=0, help="seed of the held-out split and the zero-label cap"),
                   "test_fraction": Option(0.2, float, gt=0, lt=1, help="held-out share per regressor"),
                   "C": Option(1.0, float, gt=0, help="SVR C (released code: 500)"),
                   "epsilon": Option(0.1, float, ge=0, help="SVR epsilon (released code: 0.01)"),
                   "scale": Option(False, bool, help="min-max scale X and y (released code: true)"),
                   "zero_cap": Option(0, int, ge=0, help="zero labels kept per regressor (0: all; code: 500)")},
    default_n=2000, shard_size=20)
