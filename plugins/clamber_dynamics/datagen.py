"""The ``dynamics`` data kind: contact transitions labelled by the centroidal optimizer (Ch. VI §6.5).

``clamber datagen dynamics [n=20000] [robot=talos] [sampler=boundary] [split=train] [guide=DIR]
[driver options]`` — the
core driver (:mod:`clamber.data`, docs/data.md) shards, seeds, resumes,
checks shards, reports progress, writes ``manifest.json`` and runs the
shards on joblib, Ray (``backend=ray``) or Slurm (``backend=slurm``). This
module is only the domain part: :func:`label_shard` samples random
environments and contact sequences and labels each transition with the
optimizer; :data:`DYNAMICS_DATA` declares the kind (its ``robot`` option,
the optimizer and sampler settings that define the data, the per-category
shard check and the trainer, :mod:`clamber_dynamics.train`).

A shard holds, per category ``c`` of Fig. 6.4, ``x_c`` (the encoded
transitions), ``feasible_c``, ``y_c`` (objective, final CoM and velocity in
the transition's frame; NaN when infeasible), ``status_c`` (the solver's
status code); the shard's meta holds the optimizer's solve seconds per
category (a measurement, so not an array: arrays are the same bit for bit
on every backend).

**Splits.** The environments of a shard come from the run's ``seed=``
(``SeedSequence([seed, shard])``); the seeds :data:`TEST_SEEDS` are reserved
for test data: ``split=test`` needs a seed in that range, ``split=train``
(the default) refuses one, and the trainer refuses a folder of the test
split, so no test environment is ever trained on (``clamber evaluate
dynamics`` checks the converse, :func:`check_split`).

**Samplers.** ``sampler=`` names one of :data:`~clamber_dynamics.sampling.SAMPLERS`;
``boundary`` (the default) is guided by the classifiers of ``guide=`` (the
robot's shipped models when empty), whose ``metadata.json`` SHA-256 is part
of the settings that define the data.
"""
from __future__ import annotations

import hashlib
from collections import Counter
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from clamber.app.arguments import Option
from clamber.data import DatasetSpec, Shard, ShardTask
from clamber.errors import InputError
from clamber.model.robot import RobotModel, load_robot
from clamber.model.types import HANDS

from clamber_dynamics.categories import CATEGORIES, DIMENSIONS, category_of, encode, encode_outputs
from clamber.physics.centroidal import OptimizerSettings, nominal_com
from clamber_dynamics.sampling import (
    SAMPLERS,
    Guide,
    SamplerSettings,
    candidate_transitions,
    initial_state,
    random_environment,
)
from clamber_dynamics.sequence import transition_problem

DATA_FORMAT = "clamber.dynamics-data/2"
STATUS_CODES = {"optimal": 0, "iteration_limit": 1, "infeasible": 2, "solver_error": 3}
#: environment seeds reserved for test data (``split=test``); never trained on
TEST_SEEDS = range(9000, 10000)
SPLITS = ("train", "test")


def check_split(seed: int, split: str) -> None:
    """Refuse (``InputError``) a test split outside :data:`TEST_SEEDS` and a training split inside it."""
    reserved = seed in TEST_SEEDS
    if split == "test" and not reserved:
        raise InputError(f"datagen dynamics: split=test needs seed= in the reserved test seeds "
                         f"{TEST_SEEDS.start}..{TEST_SEEDS.stop - 1}, got seed={seed}")
    if split == "train" and reserved:
        raise InputError(f"datagen dynamics: seed={seed} is reserved for test data "
                         f"({TEST_SEEDS.start}..{TEST_SEEDS.stop - 1}); use split=test or another seed")


def guide_folder(options: Mapping[str, Any]) -> Path:
    """The guide's model folder: ``guide=`` or, when empty, the robot's shipped models."""
    from clamber_dynamics.model import default_models

    return Path(str(options["guide"])) if options.get("guide") else default_models(str(options["robot"]))


@lru_cache(maxsize=4)
def _guide(folder: str, robot: str) -> Guide:
    """The classifiers of ``folder`` as a guide, on one torch thread (a worker is one core)."""
    import torch

    from clamber_dynamics.model import _cached_models

    torch.set_num_threads(1)
    models = _cached_models(folder, robot)

    def probability(category: int, inputs: np.ndarray) -> np.ndarray:
        model = models[category]
        with torch.inference_mode():
            z = (torch.as_tensor(inputs, dtype=torch.float32) - model.x_mean) / model.x_std
            return torch.sigmoid(model.classifier(z)[:, 0]).numpy().astype(float)

    return probability


def label_shard(rng: np.random.Generator, samples: int, robot: RobotModel,
                optimizer: OptimizerSettings | None = None,
                sampler: SamplerSettings | None = None,
                guide: Guide | None = None) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """``samples`` labelled transitions drawn from ``rng`` (§6.5, Fig. 6.4 right).

    ``guide`` (a classifier) picks the initial CoM state of the guided
    branches (:func:`~clamber_dynamics.sampling.initial_state`).

    Returns
    -------
    arrays, solve_seconds
        The arrays per category (see the module docstring) — a pure function of
        ``rng``'s state — and the optimizer's summed solve seconds per category
        (a measurement, so kept out of the arrays).
    """
    optimizer = optimizer or OptimizerSettings()
    sampler = sampler or SamplerSettings()
    records: dict[int, list[tuple[np.ndarray, int, np.ndarray, int, float]]] = {c: [] for c in CATEGORIES}
    counts: Counter[int] = Counter()
    visits: Counter[int] = Counter()          # states visited by number of palms in contact
    total = 0
    while total < samples:
        environment = random_environment(rng, sampler)
        stance, last = environment.start, None
        com, velocity = nominal_com(stance, robot), np.zeros(3)
        for _ in range(sampler.episode_steps):
            candidates = candidate_transitions(rng, environment, robot, stance, last, sampler)
            by_category: dict[int, list[int]] = {}
            for i, (ee, kind, child) in enumerate(candidates):
                by_category.setdefault(category_of(stance, ee, kind), []).append(i)
            chosen: list[int] = []
            while by_category and len(chosen) < sampler.branches:
                cats = sorted(by_category)
                weights = np.array([1.0 / (1.0 + counts[c]) for c in cats])
                category = cats[int(rng.choice(len(cats), p=weights / weights.sum()))]
                members = by_category[category]
                chosen.append(members.pop(int(rng.integers(len(members)))))
                if not members:
                    del by_category[category]
            feasible = []
            for i in chosen[:samples - total]:
                ee, kind, child = candidates[i]
                r0, v0 = initial_state(rng, com, velocity, sampler,
                                       lambda r, v: encode(stance, child, ee, kind, r, v)[:2], guide)
                category, x, frame = encode(stance, child, ee, kind, r0, v0)
                problem = transition_problem(stance, child, ee, kind, robot, r0, v0, optimizer, environment)
                result = problem.solve()
                if result.feasible:
                    y = encode_outputs(frame, result.objective, result.final_com, result.final_com_velocity)
                    feasible.append((i, result))
                else:
                    y = np.full(7, np.nan)
                records[category].append((x, int(result.feasible), y, STATUS_CODES.get(result.status, 3),
                                          result.solve_time_s))
                counts[category] += 1
                total += 1
            if not feasible or total >= samples:
                break
            palms = [sum(h in candidates[i][2] for h in HANDS) for i, _ in feasible]
            weights = np.array([1.0 / (1.0 + visits[p]) for p in palms])
            pick = int(rng.choice(len(feasible), p=weights / weights.sum()))
            i, result = feasible[pick]
            visits[palms[pick]] += 1
            ee, _, stance = candidates[i]
            last, com, velocity = ee, result.final_com, result.final_com_velocity
    arrays: dict[str, np.ndarray] = {}
    seconds = {str(c): float(sum(r[4] for r in records[c])) for c in CATEGORIES}
    for c in CATEGORIES:
        rows = records[c]
        arrays[f"x_{c}"] = np.array([r[0] for r in rows], dtype=np.float64).reshape(-1, DIMENSIONS[c])
        arrays[f"feasible_{c}"] = np.array([r[1] for r in rows], dtype=np.int8)
        arrays[f"y_{c}"] = np.array([r[2] for r in rows], dtype=np.float64).reshape(-1, 7)
        arrays[f"status_{c}"] = np.array([r[3] for r in rows], dtype=np.int8)
    return arrays, seconds


def make_shard(task: ShardTask) -> Shard:
    """One shard of ``task.size`` labelled transitions for the robot ``task.options['robot']``."""
    check_split(task.seed, str(task.options["split"]))
    robot = load_robot(str(task.options["robot"]))
    sampler = SAMPLERS[str(task.options["sampler"])]
    guide = _guide(str(guide_folder(task.options)), robot.name) if sampler.guide_share > 0 else None
    arrays, seconds = label_shard(task.rng(), task.size, robot, OptimizerSettings(), sampler, guide)
    per_category = {str(c): int(len(arrays[f"x_{c}"])) for c in CATEGORIES}
    feasible = int(sum(int(arrays[f"feasible_{c}"].sum()) for c in CATEGORIES))
    return Shard(arrays, {"robot": robot.name, "mass": robot.mass, "feasible": feasible,
                          "per_category": per_category, "solve_seconds": seconds}, note=f"{feasible} feasible")


def settings(options: Mapping[str, Any]) -> dict[str, Any]:
    """The robot (its name must load), the optimizer and sampler settings and the guide that define the data."""
    robot = load_robot(str(options["robot"]))
    sampler = SAMPLERS[str(options["sampler"])]
    found = {"robot": robot.name, "mass": robot.mass, "optimizer": asdict(OptimizerSettings()),
             "sampler": asdict(sampler)}
    if sampler.guide_share > 0:
        metadata = guide_folder(options) / "metadata.json"
        if not metadata.is_file():
            raise InputError(f"datagen dynamics: guide={options.get('guide') or ''!r}: no {metadata}")
        found["guide_metadata_sha256"] = hashlib.sha256(metadata.read_bytes()).hexdigest()
    return found


def check_shard(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], options: Mapping[str, Any]) -> None:
    """Every category's ``x``, ``feasible``, ``y`` present with the Fig. 6.4 input dimension; else ``ValueError``."""
    for c in CATEGORIES:
        x, f, y = arrays.get(f"x_{c}"), arrays.get(f"feasible_{c}"), arrays.get(f"y_{c}")
        if x is None or f is None or y is None or x.shape[1:] != (DIMENSIONS[c],) or len(f) != len(x) \
                or y.shape != (len(x), 7):
            raise ValueError(f"arrays of category {c} missing or of the wrong shape")


def _train(dataset: Any, options: Mapping[str, Any]) -> int:
    from clamber_dynamics.train import train

    return train(dataset, options)


#: the options of ``clamber train dynamics`` (besides the core's ``data=``)
TRAIN_OPTIONS = {
    "out": Option("models/dynamics", str, help="folder for the category models, metadata and metrics"),
    "epochs": Option(100, int, gt=0, help="training epochs per network"),
    "seed": Option(0, int, ge=0, help="seed of the held-out split, initial weights and batches"),
    "robot": Option("talos", str, help="robot the data must be for"),
    "batch": Option(128, int, gt=0, help="mini-batch size"),
    "test_fraction": Option(0.1, float, gt=0, lt=1, help="held-out share per category (at most 1000 samples)"),
    "threads": Option(0, int, ge=0, help="torch threads (0: torch's default)"),
    "balance": Option(True, bool, help="class-balanced classifier loss (both labels weigh the same)"),
    "regressors": Option("", str, help="keep the regressors of this model folder, fit only the classifiers"),
}

DYNAMICS_DATA = DatasetSpec(
    kind="dynamics", format=DATA_FORMAT,
    description="contact transitions labelled by the centroidal optimizer (Ch. VI, Fig. 6.4 categories)",
    make_shard=make_shard,
    options={"robot": Option("talos", str, help="robot whose transitions are labelled"),
             "sampler": Option("boundary", str, choices=tuple(SAMPLERS),
                               help="walk (original ranges), wide, boundary (wide + uncertainty sampling)"),
             "split": Option("train", str, choices=SPLITS,
                             help=f"test: environments from the reserved seeds "
                                  f"{TEST_SEEDS.start}..{TEST_SEEDS.stop - 1}"),
             "guide": Option("", str, help="boundary sampler: guide model folder (empty: the shipped models)")},
    settings=settings, check_shard=check_shard, train=_train, train_options=TRAIN_OPTIONS,
    default_n=20000, shard_size=250)
