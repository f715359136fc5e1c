"""The ``traversability`` data kind (Ch. V §5.5): Alg. 4 labels with the Alg. 5 features, and the SVR trainer.

``clamber datagen traversability [n=..] [scene=rubble_corridor] [max_expansions=200] [palm_limit=8]
[max_starts=0] [direction=-1] [mode=any] [driver options]`` — the core driver (:mod:`clamber.data`,
docs/data.md) shards, resumes, checks, reports and runs the shards on joblib, Ray or Slurm. One sample is one
environment of the seeded builtin family ``scene`` (the text's random rubble corridors), one torso window in it
(XY uniform over its foot surfaces' extent, θ ∈ {0, 30, 60}°: the released code keys windows by
θ mod 90°), one of the model's directions and one mode, uniformly (or the one ``direction`` /
``mode`` given, to make one regressor's data); its arrays:

* ``env_seed`` (n,), ``window`` (n, 3), ``direction`` (n,), ``mode`` (n,);
* ``features`` (n, 5): ``[S_f(v), S_p1, S_p2, S_p3, S_p4]`` of the window (Eq. 5.7 reads the mode's columns)
  with the text's geometry, ``features_robot`` the same with the robot's own
  (:meth:`~clamber_traversability.features.FeatureSettings.from_robot`), ``feature_combinations`` and
  ``feature_combinations_robot`` (n,) the features' ``|Γ|`` (pairs with both feet on a non-zero score);
* ``combinations`` (n,) Alg. 4's ``|Γ|``, ``useful`` and ``tried`` (n,) the start pairs that reached the
  cell among those tried, and ``label`` (n,) ``|Γ+|`` (Alg. 4, :func:`clamber_traversability.labels.label`).

``max_starts`` > 0 tries only that many start pairs of Γ (evenly spaced) and scales the count to
``|Γ| · useful / tried``: the label is then an **estimate** of Alg. 4's (the arrays ``useful`` and ``tried``
keep what was counted); 0 (default) is Alg. 4.

**Splits.** ``split=train`` (default) draws every environment seed from :data:`TRAIN_ENV_SEEDS`,
``split=test`` from the disjoint reserved :data:`TEST_ENV_SEEDS`, so a held-out set never shares an
environment with a training set whatever the run's ``seed=``; ``clamber train traversability test=DIR``
scores the regressors on such a set (else on a random ``test_fraction`` of ``data``), and refuses training
data drawn from the reserved seeds.

``clamber train traversability data=DIR [test=DIR] out=DIR`` fits one SVR (RBF kernel) per (direction,
mode) on the mode's Eq. 5.7 columns and writes ``regressors.npz`` and ``metrics.json``
(:mod:`clamber_traversability.training`).
"""
from __future__ import annotations

import functools
import math
from typing import Any, Mapping

import numpy as np

from clamber.app.arguments import Option
from clamber.data import DatasetSpec, Shard, ShardTask
from clamber.interfaces.segmenter import CONTACT_MODES

DATA_FORMAT = "clamber.traversability-data/1"
#: window headings of the samples (deg): the released code's 0, 30, 60 (the rest by symmetry of the grid)
HEADINGS_DEG = (0.0, 30.0, 60.0)
#: environment seeds reserved for held-out data (``split=test``); never trained on
TEST_ENV_SEEDS = range(0, 1_000_000)
#: environment seeds of training data (``split=train``)
TRAIN_ENV_SEEDS = range(1_000_000, 2**31 - 1)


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
    from clamber_traversability.features import FeatureSettings, TraversabilityFeatures
    from clamber_traversability.labels import LabelSettings, label
    from clamber_traversability.models import FeatureTraversability

    options = task.options
    rng = task.rng()
    directions = FeatureTraversability.directions[:, :2]
    settings = LabelSettings(max_expansions=int(options["max_expansions"]), palm_limit=int(options["palm_limit"]),
                             max_starts=int(options["max_starts"]), time_limit=float(options["time_limit"]))
    seeds = TEST_ENV_SEEDS if options["split"] == "test" else TRAIN_ENV_SEEDS
    rows: dict[str, list[Any]] = {k: [] for k in ARRAYS}
    for _ in range(task.size):
        env_seed = int(rng.integers(seeds.start, seeds.stop))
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
        own = TraversabilityFeatures(context.environment, FeatureSettings.from_robot(context.robot)).compute(
            window[None, :])
        result = label(context, window, directions[direction], mode, settings)
        rows["env_seed"].append(env_seed)
        rows["window"].append(window)
        rows["direction"].append(direction)
        rows["mode"].append(mode)
        rows["features"].append(np.r_[computed.foot[0, direction], computed.palm[0]])
        rows["feature_combinations"].append(int(computed.combinations[0]))
        rows["features_robot"].append(np.r_[own.foot[0, direction], own.palm[0]])
        rows["feature_combinations_robot"].append(int(own.combinations[0]))
        rows["combinations"].append(result.total)
        rows["useful"].append(result.useful)
        rows["tried"].append(result.tried)
        rows["label"].append(result.estimate)
    arrays = {name: np.array(rows[name], dtype=dtype).reshape((-1, *shape)) for name, (dtype, shape) in ARRAYS.items()}
    positive = int(np.count_nonzero(arrays["label"] > 0))
    return Shard(arrays, {"positive": positive, "estimate": bool(np.any(arrays["tried"] < arrays["combinations"]))},
                 f"{positive} traversable")


#: the arrays of a shard: dtype and per-sample shape (module docstring)
ARRAYS: dict[str, tuple[type, tuple[int, ...]]] = {
    "env_seed": (np.int64, ()), "window": (float, (3,)), "direction": (np.int64, ()), "mode": (np.int64, ()),
    "features": (float, (5,)), "feature_combinations": (np.int64, ()),
    "features_robot": (float, (5,)), "feature_combinations_robot": (np.int64, ()), "combinations": (np.int64, ()),
    "useful": (np.int64, ()), "tried": (np.int64, ()), "label": (float, ())}


def check_shard(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], options: Mapping[str, Any]) -> None:
    n = len(arrays["label"])
    for name, (_, shape) in ARRAYS.items():
        if name not in arrays or arrays[name].shape != (n, *shape):
            raise ValueError(f"array {name!r} missing or not of shape {(n, *shape)}")
    if np.any(arrays["label"] < 0) or np.any(arrays["label"] > arrays["combinations"] + 1e-9):
        raise ValueError("labels must lie in [0, ``|Γ|``]")
    seeds = TEST_ENV_SEEDS if options["split"] == "test" else TRAIN_ENV_SEEDS
    if np.any(arrays["env_seed"] < seeds.start) or np.any(arrays["env_seed"] >= seeds.stop):
        raise ValueError(f"environment seeds outside the {options['split']} range {seeds.start}..{seeds.stop - 1}")


def train(dataset, options: Mapping[str, Any]) -> int:  # type: ignore[no-untyped-def]
    """``clamber train traversability`` (:func:`clamber_traversability.training.train`)."""
    from clamber_traversability.training import train as fit_regressors

    return fit_regressors(dataset, options)


TRAVERSABILITY_DATA = DatasetSpec(
    kind="traversability", format=DATA_FORMAT,
    description="Alg. 4 traversability labels |Γ+| with the Alg. 5 features (Ch. V §5.5)",
    make_shard=make_shard,
    options={"scene": Option("rubble_corridor", str, help="seeded builtin scene family of the environments"),
             "robot": Option("talos", str, help="robot of the PFS runs"),
             "max_expansions": Option(200, int, gt=0, help="PFS expansions per start pair (Alg. 4's budget)"),
             "palm_limit": Option(8, int, ge=0, help="palm candidates per expansion (n_p,lim)"),
             "max_starts": Option(0, int, ge=0, help="start pairs tried per sample, scaled (0: all of Γ)"),
             "time_limit": Option(5.0, float, gt=0, help="PFS seconds per start pair"),
             "split": Option("train", str, choices=("train", "test"),
                             help=f"test: environments from the reserved seeds {TEST_ENV_SEEDS.start}.."
                                  f"{TEST_ENV_SEEDS.stop - 1}"),
             "direction": Option(-1, int, ge=-1, le=5, help="only this direction index (-1: uniform)"),
             "mode": Option("any", str, choices=("any", *CONTACT_MODES), help="only this mode (any: uniform)")},
    check_shard=check_shard, train=train,
    train_options={"out": Option("models/traversability", str, help="folder for regressors.npz and metrics.json"),
                   "test": Option("", str, help="held-out data folder (a split=test set; empty: test_fraction of data)"),
                   "seed": Option(0, int, ge=0, help="seed of the held-out split and the zero-label cap"),
                   "test_fraction": Option(0.2, float, gt=0, lt=1, help="held-out share without test="),
                   "geometry": Option("text", str, choices=("text", "robot"), help="features of this geometry"),
                   "one_hand": Option(False, bool, help="one shared palm regressor, mirrored (released code)"),
                   "C": Option(1.0, float, gt=0, help="SVR C (released code: 500)"),
                   "epsilon": Option(0.1, float, ge=0, help="SVR epsilon (released code: 0.01)"),
                   "scale": Option(False, bool, help="min-max scale X and y (released code: true)"),
                   "log_features": Option(False, bool, help="fit on log(1 + features)"),
                   "zero_cap": Option(0, int, ge=0, help="zero labels kept per regressor (0: all; code: 500)")},
    default_n=2000, shard_size=20)
