"""Batched predictions of the learned dynamics model for the planner (§6.5–6.6).

:class:`LearnedDynamics` answers, for a batch of transitions, whether each
is dynamically feasible, its dynamics cost d_dyn (the predicted objective)
and the CoM position and velocity it ends in — one network call per
category present in the batch (a planner expansion is one batch). The
parent's CoM state is ``state.com``/``state.com_velocity``, or the nominal
CoM at rest when unset (the start state).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Sequence

import numpy as np

from clamber.robot import RobotModel
from clamber.types import Transition

from clamber_dynamics.categories import Frame, encode_batch
from clamber_dynamics.sequence import nominal_com

MODELS_DIR = Path(__file__).resolve().parent / "models"


def default_models(robot: str) -> Path:
    """The shipped model folder of ``robot`` (``clamber_dynamics/models/<robot>``)."""
    return MODELS_DIR / robot


@lru_cache(maxsize=8)
def _cached_models(directory: str, robot: str) -> dict:  # type: ignore[type-arg]
    from clamber_dynamics.networks import load_models  # torch is imported only when a model is used

    return load_models(directory, robot)


@dataclass
class Predictions:
    """Per transition: feasible, probability, predicted cost (≥ 0), final CoM and velocity (world)."""

    feasible: np.ndarray
    probability: np.ndarray
    cost: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    categories: np.ndarray


class LearnedDynamics:
    """The 10 per-category networks of one robot, loaded once (cached per folder).

    ``threads`` > 0 sets torch's intra-op threads (process-wide) — 1 by
    default: the planner is single-threaded, as in §6.7, and a batch of one
    expansion is too small to gain from more.
    """

    def __init__(self, robot: RobotModel, models: str | Path | None = None, threshold: float = 0.5,
                 threads: int = 1) -> None:
        self.robot = robot
        self.directory = Path(models) if models else default_models(robot.name)
        self.models = _cached_models(str(self.directory.resolve()), robot.name)
        if threads > 0:
            import torch

            torch.set_num_threads(threads)   # small batches: extra threads only add contention
        self.threshold = threshold
        self.calls = 0

    def predict(self, transitions: Sequence[Transition]) -> Predictions:
        n = len(transitions)
        feasible = np.zeros(n, dtype=bool)
        probability = np.zeros(n)
        cost = np.zeros(n)
        com = np.zeros((n, 3))
        velocity = np.zeros((n, 3))
        categories = np.zeros(n, dtype=np.int64)
        by_parent: dict[int, list[int]] = {}
        for i, t in enumerate(transitions):
            by_parent.setdefault(id(t.parent), []).append(i)
        groups: dict[int, list[tuple[int, np.ndarray, Frame]]] = {}
        for members in by_parent.values():
            parent = transitions[members[0]].parent
            r0 = nominal_com(parent.stance, self.robot) if parent.com is None else parent.com
            v0 = np.zeros(3) if parent.com_velocity is None else parent.com_velocity
            moves = []
            for i in members:
                t = transitions[i]
                contact = t.contact
                moves.append((t.action.end_effector, t.action.type, None if contact is None else contact.position,
                              None if contact is None else contact.rotation))
            cats, vectors, frames = encode_batch(parent.stance, moves, r0, v0)
            for i, category, x, frame in zip(members, cats, vectors, frames):
                categories[i] = category
                groups.setdefault(int(category), []).append((i, x, frame))
        for category, entries in groups.items():
            p, outputs = self.models[category].predict(np.array([e[1] for e in entries]))
            self.calls += 1
            rows = np.array([e[0] for e in entries])
            probability[rows] = p
            feasible[rows] = p >= self.threshold
            cost[rows] = outputs[:, 0]
            by_frame: dict[int, list[int]] = {}
            for k, entry in enumerate(entries):
                by_frame.setdefault(id(entry[2]), []).append(k)
            for subset in by_frame.values():
                frame = entries[subset[0]][2]
                com[rows[subset]] = frame.point_out(outputs[subset, 1:4])
                velocity[rows[subset]] = frame.vector_out(outputs[subset, 4:7])
        return Predictions(feasible, probability, np.maximum(cost, 0.0), com, velocity, categories)
