"""Learned centroidal dynamics of contact transitions (Ch. VI §6.5–6.6)."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from clamber.model.types import Transition


@dataclass
class TransitionDynamics:
    """The predicted dynamics of ``n`` transitions (arrays over the batch, world frame).

    Attributes
    ----------
    probability
        ``(n,)`` P(feasible) ∈ [0, 1]: that a centroidal trajectory satisfying
        Eq. 6.3 and the contact constraints exists for the transition.
    objective
        ``(n,)`` the predicted optimal objective of Eqs. 6.4–6.5 (≥ 0,
        dimensionless: momenta in SI units, forces normalised by the weight) —
        ``d_dyn`` of the Eq. 6.6 edge cost.
    com
        ``(n, 3)`` CoM position (m) at the end of the transition.
    com_velocity
        ``(n, 3)`` CoM velocity (m/s) at the end of the transition.
    """

    probability: np.ndarray
    objective: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.probability)
        shapes = {"probability": (n,), "objective": (n,), "com": (n, 3), "com_velocity": (n, 3)}
        for name, shape in shapes.items():
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != shape:
                raise ValueError(f"TransitionDynamics.{name} has shape {value.shape}, expected {shape}")


class DynamicsModel(ABC):
    """Predicts, for a batch of contact transitions, what the centroidal optimizer would find (Ch. VI).

    A transition ``parent → child`` moves one end effector (``move``, ``add``
    or ``break``) with the Ch. VI §6.7 timing: a shift phase on the parent's
    contacts, then a swing phase on the support. It starts from the parent's
    CoM state — ``parent.get(COM_STATE)``
    (:data:`clamber.model.extensions.COM_STATE`), or at rest at the nominal
    CoM (:func:`clamber.physics.centroidal.nominal_com`) where none is
    attached — and the optimizer (Eqs. 6.3–6.5,
    :mod:`clamber.physics.centroidal`) decides whether a trajectory exists,
    its optimal objective and the CoM state it ends in.

    Contract: one call per batch (a planner expansion is one batch), rows in
    the order of the transitions, each row independent of the others in the
    batch (predicting a subset gives the same rows), deterministic, and an
    empty batch returns empty arrays. Checked by
    :func:`clamber.testing.check_dynamics_model`.
    """

    @abstractmethod
    def predict(self, transitions: Sequence[Transition]) -> TransitionDynamics:
        """The predicted feasibility, objective and final CoM state of each transition."""
