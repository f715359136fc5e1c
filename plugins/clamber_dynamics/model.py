"""Batched predictions of the learned dynamics model for the planner (§6.5–6.6).

:class:`LearnedDynamics` answers, for a batch of transitions, whether each
is dynamically feasible, its dynamics cost d_dyn (the predicted objective)
and the CoM position and velocity it ends in — one network call per
category present in the batch (a planner expansion is one batch). The
parent's CoM state is its :data:`~clamber.model.extensions.COM_STATE`, or the
nominal CoM at rest when unset (the start state).

It implements the core's :class:`~clamber.interfaces.DynamicsModel`. The
planner calls it once per expansion, with some 60–80 transitions, so the
whole call is kept vectorised: one Python pass over the transitions (their
moves and new contacts), the encoding of the batch in a few array operations
(:func:`~clamber_dynamics.categories.encode_batch`), one fused float32
forward pass per category (:class:`~clamber_dynamics.networks.FusedNetworks`)
and one mapping of the outputs back to the world frame.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from clamber.interfaces import DynamicsModel, TransitionDynamics
from clamber.model.extensions import COM_STATE
from clamber.model.robot import RobotModel
from clamber.model.types import ActionType, State, Transition
from clamber.physics.centroidal import nominal_com

from clamber_dynamics.categories import EncodedBatch, encode_batch

if TYPE_CHECKING:
    from clamber_dynamics.networks import FusedNetworks

MODELS_DIR = Path(__file__).resolve().parent / "models"
_BREAK = ActionType.BREAK


def default_models(robot: str) -> Path:
    """The shipped model folder of ``robot`` (``clamber_dynamics/models/<robot>``)."""
    return MODELS_DIR / robot


@lru_cache(maxsize=8)
def _cached_models(directory: str, robot: str) -> dict:  # type: ignore[type-arg]
    from clamber_dynamics.networks import load_models  # torch is imported only when a model is used

    return load_models(directory, robot)


@lru_cache(maxsize=8)
def _cached_networks(directory: str, robot: str) -> FusedNetworks:
    from clamber_dynamics.networks import FusedNetworks

    return FusedNetworks(_cached_models(directory, robot))


@dataclass
class Predictions(TransitionDynamics):
    """:class:`~clamber.interfaces.TransitionDynamics` and, per transition, the verdict and the category.

    Attributes
    ----------
    feasible
        ``(n,)`` ``probability >= threshold`` of the model.
    categories
        ``(n,)`` Fig. 6.4 category (1–10) of each transition.
    """

    feasible: np.ndarray
    categories: np.ndarray


class LearnedDynamics(DynamicsModel):
    """The 10 per-category networks of one robot, loaded once (cached per folder).

    Parameters
    ----------
    robot
        The robot; its name selects the shipped models and is checked against the model files.
    models
        Folder of the trained models; ``None``: the ones shipped for the robot.
    threshold
        A transition is feasible when the classifier's probability is at least this.
    threads
        > 0 sets torch's intra-op threads (process-wide) — 1 by default: the
        planner is single-threaded, as in §6.7, and a batch of one expansion
        is too small to gain from more.

    Attributes
    ----------
    models : dict
        Per category, the loaded :class:`~clamber_dynamics.networks.CategoryModel`
        (the torch modules, as training uses them).
    networks
        What :meth:`predict` calls, once per batch: ``networks.predict(inputs,
        categories) -> (probability, outputs)`` for the encoded rows of all
        categories — :class:`~clamber_dynamics.networks.FusedNetworks`, the
        fused float32 forward pass of the same weights. The reference path (the
        torch modules, per category) has the same contract in
        ``benchmarks/bench_dynamics.py``.
    calls : int
        Network calls so far (one per category present in each batch).
    """

    def __init__(self, robot: RobotModel, models: str | Path | None = None, threshold: float = 0.5,
                 threads: int = 1) -> None:
        self.robot = robot
        self.directory = Path(models) if models else default_models(robot.name)
        key = (str(self.directory.resolve()), robot.name)
        self.models = _cached_models(*key)
        self.networks = _cached_networks(*key)
        if threads > 0:
            import torch

            torch.set_num_threads(threads)   # small batches: extra threads only add contention
        self.threshold = threshold
        self.calls = 0

    def predict(self, transitions: Sequence[Transition]) -> Predictions:
        """Feasibility, objective, final CoM and velocity of each transition (world frame).

        Transitions are encoded per parent state (normally the batch is one
        expansion: one parent), then each category present in the whole batch
        is one network call.
        """
        n = len(transitions)
        groups = [(rows, self._encode(parent, transitions if rows is None else [transitions[i] for i in rows]))
                  for parent, rows in _by_parent(transitions)]
        if len(groups) == 1:
            batch = groups[0][1]
            inputs, categories = batch.inputs, batch.categories
        else:
            inputs = np.zeros((n, max((b.inputs.shape[1] for _, b in groups), default=0)))
            categories = np.zeros(n, dtype=np.int64)
            for rows, batch in groups:
                inputs[rows, :batch.inputs.shape[1]] = batch.inputs
                categories[rows] = batch.categories
        probability, outputs = self.networks.predict(inputs, categories)
        self.calls += len({c for _, batch in groups for c in batch.present})
        if len(groups) == 1:
            com, velocity = groups[0][1].com_out(outputs[:, 1:7])
        else:
            com, velocity = np.zeros((n, 3)), np.zeros((n, 3))
            for rows, batch in groups:
                com[rows], velocity[rows] = batch.com_out(outputs[rows, 1:7])
        probability = probability.astype(float)
        # the objective is already ≥ 0 (the networks' ReLU); the categories are the encoding's int64 array
        return Predictions(probability, outputs[:, 0].astype(float), com, velocity,
                           probability >= self.threshold, np.asarray(categories, dtype=np.int64))

    def _encode(self, parent: State, transitions: Sequence[Transition]) -> EncodedBatch:
        """The network inputs of one parent's transitions (one Python pass, then :func:`encode_batch`)."""
        moves = [(t.action.end_effector, t.action.type) for t in transitions]
        new = [t.child.stance.contacts[ee] for t, (ee, kind) in zip(transitions, moves) if kind is not _BREAK]
        positions = [contact.position for contact in new]
        rotations = [contact.rotation for contact in new]
        stance = parent.stance
        state = parent.get(COM_STATE)
        r0 = nominal_com(stance, self.robot) if state is None else state.com
        v0 = np.zeros(3) if state is None else state.com_velocity
        return encode_batch(stance, moves, positions, rotations, r0, v0)


def _by_parent(transitions: Sequence[Transition]) -> list[tuple[State, np.ndarray | None]]:
    """``(parent, rows)`` per distinct parent (by identity); ``rows`` is ``None`` when there is only one."""
    if not transitions:
        return []
    first = transitions[0].parent
    if all(t.parent is first for t in transitions):
        return [(first, None)]
    groups: dict[int, tuple[State, list[int]]] = {}
    for i, t in enumerate(transitions):
        groups.setdefault(id(t.parent), (t.parent, []))[1].append(i)
    return [(parent, np.array(rows)) for parent, rows in groups.values()]
