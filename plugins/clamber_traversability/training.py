"""``clamber train traversability``: one RBF SVR per (direction, mode) on Alg. 4 labels (Ch. V §5.5).

``clamber train traversability data=DIR [test=DIR] [out=DIR] [geometry=text|robot] [one_hand=false]
[C=1] [epsilon=0.1] [scale=false] [log_features=false] [zero_cap=0] [test_fraction=0.2] [seed=0]``

Each regressor reads its mode's Eq. 5.7 columns of the stored features
(``features`` for ``geometry=text``, ``features_robot`` for ``robot``) and
predicts ``|Γ+|``. The text gives no SVR settings: scikit-learn's (C = 1,
ε = 0.1, γ = ``scale``) are the default; ``C=500 epsilon=0.01 scale=true
zero_cap=500`` are the released code's (min–max scaled X and y, at most 500
zero labels per regressor); ``log_features=true`` fits on ``log(1 + x)`` (the
foot score spans 0 to ``|A(v)|`` ≈ 10³ with most windows near 0). ``one_hand=true`` is the released code's shared
palm regressor: per direction ``v`` one SVR on the left-palm samples at ``v``
and the right-palm samples at the mirrored direction with their quadrants
mirrored (``[S_f, S_p4, S_p3]``: front-right ↔ front-left), serving the right
palm by the same mirror.

Held out: the samples of ``test=DIR`` (a ``split=test`` set, environments from
the reserved seeds) when given, else a random ``test_fraction`` of ``data``;
training data from the reserved seeds is refused. The metrics (MAE, R²,
Spearman ρ, label distribution) are of the released prediction: clipped to
``[0, ceiling]`` and 0 where S_f = 0 (:mod:`.regressors`, :mod:`.svr_model`).
Writes ``regressors.npz`` (:func:`~clamber_traversability.regressors.save_regressors`)
and ``metrics.json`` (per regressor, pooled per mode and over all, with the data's provenance and
these options).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from clamber.errors import InputError
from clamber.interfaces.segmenter import CONTACT_MODES
from clamber_traversability.regressors import RBFRegressor, save_regressors

#: Eq. 5.7's feature columns of each mode in the stored features (S_f, S_p1 … S_p4)
MODE_COLUMNS: tuple[tuple[int, ...], ...] = ((0,), (0, 1, 2), (0, 3, 4), (0, 1, 2, 3, 4))
#: the right palm's columns seen as a left palm's in the mirrored world (S_p4 front, S_p3 back)
MIRRORED_RIGHT = (0, 4, 3)
ARRAY_NAMES = ["env_seed", "direction", "mode", "features", "features_robot", "label"]


def mirrored_directions(directions: np.ndarray) -> np.ndarray:
    """Index of each direction ``(dx, dy)`` mirrored to ``(dx, −dy)``."""
    mirror = directions[:, :2] * np.array([1.0, -1.0])
    return np.array([int(np.argmin(np.linalg.norm(directions[:, :2] - m, axis=1))) for m in mirror])


def open_floor_foot_score(torso_resolution: float = 0.15) -> np.ndarray:
    """S_f(v) of an open floor (every foot score 1): ``|A(v)|`` per direction."""
    from clamber_traversability.features import FeatureSettings
    from clamber_traversability.step_model import translation_tuples

    settings = FeatureSettings()
    tuples = translation_tuples(np.asarray(settings.steps, dtype=float), torso_resolution)
    return np.bincount(tuples.direction, minlength=len(tuples.directions)).astype(float)


def _rows(data: Mapping[str, np.ndarray], direction: int, mode: int, geometry: str, one_hand: bool,
          mirror: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) one regressor learns from (module docstring: ``one_hand`` pools the mirrored right palm)."""
    features = _features(data, geometry)
    own = (data["direction"] == direction) & (data["mode"] == mode)
    x, y = features[own][:, list(MODE_COLUMNS[mode])], data["label"][own]
    if one_hand and mode == 1:
        twin = (data["direction"] == mirror[direction]) & (data["mode"] == 2)
        x = np.concatenate([x, features[twin][:, list(MIRRORED_RIGHT)]])
        y = np.concatenate([y, data["label"][twin]])
    return x, y


def _features(data: Mapping[str, np.ndarray], geometry: str) -> np.ndarray:
    return data["features" if geometry == "text" else "features_robot"]


def released_prediction(regressor: RBFRegressor, x: np.ndarray) -> np.ndarray:
    """The model's answer: clipped to ``[0, ceiling]``, 0 where S_f = 0 (column 0)."""
    return np.where(x[:, 0] > 0.0, regressor.predict(x), 0.0)


def _distribution(y: np.ndarray) -> dict[str, Any]:
    return {"quantiles": np.quantile(y, [0, 0.25, 0.5, 0.75, 1]).tolist() if len(y) else [],
            "zero_share": float(np.mean(y == 0)) if len(y) else None}


def _scores(predicted: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    from scipy.stats import spearmanr
    from sklearn.metrics import mean_absolute_error, r2_score

    if len(y) < 2:
        return {}
    rho = spearmanr(predicted, y).statistic if np.ptp(y) > 0 and np.ptp(predicted) > 0 else float("nan")
    return {"mae": float(mean_absolute_error(y, predicted)),
            "r2": float(r2_score(y, predicted)) if np.ptp(y) > 0 else None,
            "spearman": float(rho) if np.isfinite(rho) else None}


def _pooled(parts: dict[str, list[tuple[np.ndarray, np.ndarray]]]) -> dict[str, Any]:
    """The held-out scores of every direction's regressor together, per mode and over all modes."""
    joined = {mode: (np.concatenate([p for p, _ in v]), np.concatenate([y for _, y in v])) for mode, v in parts.items()}
    out = {mode: {"test": int(len(y)), **_scores(p, y)} for mode, (p, y) in joined.items()}
    if joined:
        p, y = (np.concatenate([v[k] for v in joined.values()]) for k in (0, 1))
        out["every regressor"] = {"test": int(len(y)), **_scores(p, y)}
    return out


def fit(x: np.ndarray, y: np.ndarray, options: Mapping[str, Any], ceiling_x: np.ndarray | None,
        columns: tuple[int, ...]) -> RBFRegressor:
    """One SVR on ``(x, y)`` with the options' settings; the ceiling at ``ceiling_x`` (None: the top label)."""
    from sklearn.svm import SVR

    scale, log_features = bool(options["scale"]), bool(options["log_features"])
    t = np.log1p(x) if log_features else x
    lo_x, hi_x = t.min(axis=0), t.max(axis=0)
    x_lo = lo_x if scale else np.zeros(x.shape[1])
    x_span = np.where(hi_x > lo_x, hi_x - lo_x, 1.0) if scale else np.ones(x.shape[1])
    y_lo = float(y.min()) if scale else 0.0
    y_span = float(np.ptp(y)) if scale and np.ptp(y) > 0 else 1.0
    svr = SVR(kernel="rbf", C=float(options["C"]), epsilon=float(options["epsilon"]), gamma="scale")
    svr.fit((t - x_lo) / x_span, (y - y_lo) / y_span)
    regressor = RBFRegressor.from_svr(svr, x_lo, x_span, y_lo, y_span, columns, log_features=log_features)
    ceiling = float(y.max()) if ceiling_x is None else max(float(regressor.raw(ceiling_x[None, :])[0]), 0.0)
    return RBFRegressor(**{**regressor.__dict__, "ceiling": ceiling})


def provenance(dataset) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """How a data folder was made, from its manifest: the command, its options, shards and label seconds."""
    manifest = dataset.manifest or {}
    options = manifest.get("options") or {}
    made = (manifest.get("shards_made") or {}).values()
    command = " ".join(["clamber datagen traversability", f"n={manifest.get('n')}", f"seed={manifest.get('seed')}",
                        *(f"{k}={v}" for k, v in sorted(options.items()))])
    return {"path": str(dataset.path), "sha256": dataset.sha256, "command": command, "options": options,
            "complete": manifest.get("complete"), "shards": len(dataset.shards),
            "label_seconds": float(sum(s.get("seconds", 0.0) for s in made)), "versions": manifest.get("versions")}


def train(dataset, options: Mapping[str, Any]) -> int:  # type: ignore[no-untyped-def]
    """Fit, score and write the regressors (module docstring); exit status."""
    from clamber.data import open_dataset
    from clamber_traversability.datagen import TEST_ENV_SEEDS, TRAVERSABILITY_DATA
    from clamber_traversability.models import FeatureTraversability

    data = dataset.concatenate(ARRAY_NAMES)
    if np.any((data["env_seed"] >= TEST_ENV_SEEDS.start) & (data["env_seed"] < TEST_ENV_SEEDS.stop)):
        raise InputError(f"train traversability: data={dataset.path} holds environments of the reserved test "
                         f"seeds {TEST_ENV_SEEDS.start}..{TEST_ENV_SEEDS.stop - 1}; train on a split=train set")
    held = open_dataset(Path(str(options["test"])), TRAVERSABILITY_DATA) if options["test"] else None
    rng = np.random.default_rng(int(options["seed"]))
    if held is None:
        mask = rng.random(len(data["label"])) < float(options["test_fraction"])
        data, test_data = ({k: v[~mask] for k, v in data.items()}, {k: v[mask] for k, v in data.items()})
    else:
        test_data = held.concatenate(ARRAY_NAMES)
    geometry, one_hand = str(options["geometry"]), bool(options["one_hand"])
    mirror = mirrored_directions(FeatureTraversability.directions)
    floor = open_floor_foot_score()
    regressors: dict[str, RBFRegressor] = {}
    metrics: dict[str, Any] = {}
    pooled: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    # the right palm last: with one_hand it is the left palm's regressor of the mirrored direction
    for mode in (0, 1, 3, 2):
        for direction in range(len(FeatureTraversability.directions)):
            key = f"{direction}/{CONTACT_MODES[mode]}"
            x, y = _rows(data, direction, mode, geometry, one_hand, mirror)
            twin = f"{mirror[direction]}/{CONTACT_MODES[1]}"
            shared = one_hand and mode == 2 and twin in regressors
            if shared:
                regressor = RBFRegressor(**{**regressors[twin].__dict__, "columns": MIRRORED_RIGHT})
                x, y = _rows(data, mirror[direction], 1, geometry, one_hand, mirror)
            elif len(y) >= 2:
                cap = int(options["zero_cap"])
                zero = np.flatnonzero(y == 0)
                if cap and len(zero) > cap:
                    keep = np.setdiff1d(np.arange(len(y)), rng.choice(zero, len(zero) - cap, replace=False))
                    x, y = x[keep], y[keep]
                ceiling_x = np.array([floor[direction]]) if mode == 0 else None
                regressor = fit(x, y, options, ceiling_x, MODE_COLUMNS[mode])
            else:
                metrics[key] = {"samples": int(len(y)), "skipped": "fewer than 2 training samples"}
                continue
            rows = (test_data["direction"] == direction) & (test_data["mode"] == mode)
            x_test, y_test = _features(test_data, geometry)[rows][:, list(regressor.columns)], test_data["label"][rows]
            regressors[key] = regressor
            predicted = released_prediction(regressor, x_test)
            pooled.setdefault(CONTACT_MODES[mode], []).append((predicted, y_test))
            metrics[key] = {"samples": int(len(y)), "shared_with": twin if shared else None,
                            "support_vectors": int(len(regressor.dual_coef)),
                            "test": int(len(y_test)), "ceiling": regressor.ceiling,
                            "train_labels": _distribution(y), "test_labels": _distribution(y_test),
                            **_scores(predicted, y_test)}
    out = Path(str(options["out"]))
    out.mkdir(parents=True, exist_ok=True)
    save_regressors(out / "regressors.npz", regressors, geometry)
    record = {"data": {**provenance(dataset), "train_samples": int(len(data["label"]))},
              "test": None if held is None else {**provenance(held), "samples": int(len(test_data["label"]))},
              "options": dict(options), "regressors": metrics, "pooled": _pooled(pooled)}
    (out / "metrics.json").write_text(json.dumps(record, indent=1, default=str))
    print(f"clamber train traversability: {len(regressors)} regressors, metrics in {out / 'metrics.json'}")
    return 0
