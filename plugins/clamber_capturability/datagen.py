"""The ``capturability`` data kind: capture problems labelled by the centroidal optimiser (§7.5).

``clamber datagen capturability [n=40000] [robot=talos] [split=train|test] [networks=[0,1,2,3]] [driver options]`` —
the core driver (:mod:`clamber.data`, docs/data.md) shards, seeds, resumes,
checks shards, reports progress, writes ``manifest.json`` and runs the shards
on joblib, Ray (``backend=ray``) or Slurm (``backend=slurm``). This module is
the domain part: :func:`label_shard` draws capture problems
(:mod:`clamber_capturability.sampling`), sample ``j`` of a shard of option
``networks[j mod len(networks)]`` (``networks=``, default all four Fig. 7.3
options; ``networks=[0,1]`` spends the optimiser's time on the zero-step and
other-foot classifiers only), and labels each with
:func:`~clamber_capturability.labels.capture_feasible`. A folder made before
``networks=`` existed holds all four options (its shards' options lack the key,
which the core driver reads as the default: it resumes and trains as before).

Held-out data comes from a **reserved seed range**, :data:`TEST_SEEDS`:
``split=test`` must use a ``seed=`` in it and ``split=train`` one outside it
(exit 2 otherwise), so no training shard shares a random stream with a test
shard. A shard holds per option ``c`` (Fig. 7.3) ``x_c`` (the encoded inputs,
:mod:`clamber_capturability.features`) and ``y_c`` (1: capturable); its meta
holds the optimiser's seconds per option (a measurement, kept out of the
arrays, which are the same bit for bit on every backend).
"""
from __future__ import annotations

import time
from dataclasses import asdict
from typing import Any, Mapping

import numpy as np

from clamber.app.arguments import Option
from clamber.data import DatasetSpec, Shard, ShardTask
from clamber.errors import InputError
from clamber.interfaces.capturability_model import CaptureOption, CaptureQueries
from clamber.model.robot import RobotModel, load_robot
from clamber.model.types import Stance

from clamber_capturability import labels
from clamber_capturability.features import DIMENSIONS, encode_query
from clamber_capturability.sampling import SamplerSettings, sample_capture

DATA_FORMAT = "clamber.capturability-data/1"
#: the reserved seeds of held-out data (``split=test``); training data never uses them
TEST_SEEDS = range(900_000, 901_000)


#: every Fig. 7.3 capture option, the default of ``networks=``
ALL_NETWORKS = tuple(int(c) for c in CaptureOption)


def capture_networks(value: Any) -> tuple[int, ...]:
    """The ``networks=`` option as distinct capture options in increasing order; ``InputError`` otherwise."""
    values = list(value) if isinstance(value, (list, tuple)) else [value]
    if not values or any(isinstance(v, bool) or not isinstance(v, int) or v not in ALL_NETWORKS for v in values) \
            or len(set(values)) != len(values):
        raise InputError(f"datagen capturability: networks={value!r} must be a non-empty list of distinct capture "
                         f"options from {list(ALL_NETWORKS)} (Fig. 7.3: 0 zero-step, 1 other foot, 2 same-side "
                         f"palm, 3 opposite-side palm)")
    return tuple(sorted(values))


def label_shard(rng: np.random.Generator, samples: int, robot: RobotModel,
                sampler: SamplerSettings | None = None,
                networks: tuple[int, ...] = ALL_NETWORKS) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """``samples`` labelled capture problems drawn from ``rng``: the arrays per option and the solve seconds.

    Sample ``j`` is a problem of option ``networks[j mod len(networks)]``; the other options get empty arrays.
    """
    sampler = sampler or SamplerSettings()
    rows: dict[int, tuple[list[np.ndarray], list[int]]] = {int(c): ([], []) for c in CaptureOption}
    seconds = {str(int(c)): 0.0 for c in CaptureOption}
    for j in range(samples):
        option = CaptureOption(networks[j % len(networks)])
        sample = sample_capture(rng, option, robot, sampler)
        queries = CaptureQueries([Stance({sample.standing.end_effector: sample.standing})], np.array([int(option)]),
                                 [sample.capture], sample.com[None], sample.linear_momentum[None], np.zeros((1, 3)))
        started = time.perf_counter()
        label = bool(labels.capture_feasible(queries, robot)[0])
        seconds[str(int(option))] += time.perf_counter() - started
        _, x = encode_query(sample.standing, sample.capture, sample.com, sample.linear_momentum)
        rows[int(option)][0].append(x)
        rows[int(option)][1].append(int(label))
    arrays: dict[str, np.ndarray] = {}
    for c in CaptureOption:
        xs, ys = rows[int(c)]
        arrays[f"x_{int(c)}"] = np.array(xs, dtype=np.float64).reshape(len(xs), DIMENSIONS[c])
        arrays[f"y_{int(c)}"] = np.array(ys, dtype=np.int8)
    return arrays, seconds


def check_split(seed: int, split: str) -> None:
    """``InputError`` unless ``seed`` lies in :data:`TEST_SEEDS` exactly when ``split`` is ``test``."""
    reserved = seed in TEST_SEEDS
    if reserved != (split == "test"):
        raise InputError(f"datagen capturability: seed={seed} with split={split}: held-out data uses the reserved "
                         f"seeds {TEST_SEEDS.start}..{TEST_SEEDS.stop - 1} and training data any other seed")


def make_shard(task: ShardTask) -> Shard:
    """One shard of ``task.size`` labelled capture problems for ``task.options['robot']``."""
    check_split(task.seed, str(task.options["split"]))
    robot = load_robot(str(task.options["robot"]))
    networks = capture_networks(task.options.get("networks", list(ALL_NETWORKS)))
    arrays, seconds = label_shard(task.rng(), task.size, robot, SamplerSettings(), networks)
    positives = {str(int(c)): int(arrays[f"y_{int(c)}"].sum()) for c in CaptureOption}
    return Shard(arrays, {"robot": robot.name, "mass": robot.mass, "split": task.options["split"],
                          "positives": positives, "solve_seconds": seconds},
                 note=f"{sum(positives.values())} capturable")


def settings(options: Mapping[str, Any]) -> dict[str, Any]:
    """The robot (its name must load), the optimiser, label and sampler settings that define the data.

    ``networks=`` is checked here (:func:`capture_networks`); it is recorded with the options.
    """
    capture_networks(options["networks"])
    robot = load_robot(str(options["robot"]))
    return {"robot": robot.name, "mass": robot.mass, "optimizer": asdict(labels.capture_settings()),
            "labels": {"settle_steps": labels.SETTLE_STEPS, "swing_durations": list(labels.SWING_DURATIONS),
                       "angular_tolerance": labels.ANGULAR_TOLERANCE},
            "sampler": asdict(SamplerSettings()), "test_seeds": [TEST_SEEDS.start, TEST_SEEDS.stop]}


def check_shard(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], options: Mapping[str, Any]) -> None:
    """Every option's ``x`` and ``y`` present with the Fig. 7.3 input dimension; else ``ValueError``."""
    for c in CaptureOption:
        x, y = arrays.get(f"x_{int(c)}"), arrays.get(f"y_{int(c)}")
        if x is None or y is None or x.shape[1:] != (DIMENSIONS[c],) or y.shape != (len(x),):
            raise ValueError(f"arrays of capture option {int(c)} missing or of the wrong shape")


def _train(dataset: Any, options: Mapping[str, Any]) -> int:
    from clamber_capturability.train import train

    return train(dataset, options)


#: the options of ``clamber train capturability`` (besides the core's ``data=``)
TRAIN_OPTIONS = {
    "out": Option("models/capturability", str, help="folder for capture_0..3.pt, metadata.json and metrics.json"),
    "more": Option([], list, help="further training data folders ([A,B]; e.g. networks=[0,1] runs), "
                                   "joined with data= per network"),
    "test": Option([], list, help="held-out data folders (split=test, reserved seeds; one or [A,B]); none: "
                                  "metrics on the validation split only"),
    "balanced": Option(1000, int, gt=0, help="at most this many rows per class in the balanced held-out set"),
    "epochs": Option(60, int, gt=0, help="training epochs per network"),
    "lr": Option(1e-3, float, gt=0, help="Adam learning rate (the schedule's start)"),
    "schedule": Option("constant", str, choices=("constant", "cosine"),
                       help="learning rate: constant, or cosine annealing to 0 over the epochs"),
    "weight_decay": Option(0.0, float, ge=0, help="decoupled weight decay (AdamW); 0: Adam"),
    "batch": Option(256, int, gt=0, help="mini-batch size"),
    "validation": Option(0.2, float, gt=0, lt=1, help="validation share of the training data"),
    "seed": Option(0, int, ge=0, help="seed of the validation split, initial weights and batches"),
    "robot": Option("talos", str, help="robot the data must be for"),
}

CAPTURABILITY_DATA = DatasetSpec(
    kind="capturability", format=DATA_FORMAT,
    description="zero-/one-step capture problems labelled by the centroidal optimizer (Ch. VII, Fig. 7.3 options)",
    make_shard=make_shard,
    options={"robot": Option("talos", str, help="robot whose capture problems are labelled"),
             "split": Option("train", str, choices=("train", "test"),
                             help=f"train, or test: held-out data from the reserved seeds "
                                  f"{TEST_SEEDS.start}..{TEST_SEEDS.stop - 1}"),
             "networks": Option(list(ALL_NETWORKS), list,
                                help="capture options drawn, in turn (Fig. 7.3: 0 zero-step, 1 other foot, "
                                     "2 same-side palm, 3 opposite-side palm)")},
    settings=settings, check_shard=check_shard, train=_train, train_options=TRAIN_OPTIONS,
    default_n=40000, shard_size=200)
