"""Learned capturability: can a disturbed state be brought to rest with zero or one more contact (Ch. VII)."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import IntEnum
from typing import Sequence

from clamber.interfaces.base import Strategy
import numpy as np

from clamber.model.types import Contact, Stance


class CaptureOption(IntEnum):
    """The four capture options of Fig. 7.3 (one classifier each)."""

    ZERO_STEP = 0            #: stop on the standing contacts
    OTHER_FOOT = 1           #: one step of the other foot
    SAME_SIDE_PALM = 2       #: one palm contact on the moving side
    OPPOSITE_SIDE_PALM = 3   #: one palm contact on the other side


@dataclass(frozen=True)
class CaptureQueries:
    """``n`` capture problems (§7.3), world frame.

    Attributes
    ----------
    standing
        The contacts held when the disturbance hits (for Fig. 7.3's networks, one foot).
    option
        ``(n,)`` :class:`CaptureOption` of each query.
    capture
        The contact made by a one-step option; ``None`` for ``ZERO_STEP``.
    com
        ``(n, 3)`` CoM position r₀ (m).
    linear_momentum
        ``(n, 3)`` l₀ after the push (kg·m/s).
    angular_momentum
        ``(n, 3)`` k₀ about the CoM (kg·m²/s; zero in §7.5's data).
    """

    standing: Sequence[Stance]
    option: np.ndarray
    capture: Sequence[Contact | None]
    com: np.ndarray
    linear_momentum: np.ndarray
    angular_momentum: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.standing)
        if len(self.capture) != n or np.shape(self.option) != (n,):
            raise ValueError("CaptureQueries: one option and one capture contact per standing stance")
        for name in ("com", "linear_momentum", "angular_momentum"):
            if np.shape(getattr(self, name)) != (n, 3):
                raise ValueError(f"CaptureQueries.{name} must be (n, 3)")
        for option, contact in zip(np.asarray(self.option).tolist(), self.capture):
            if (option == CaptureOption.ZERO_STEP) != (contact is None):
                raise ValueError("CaptureQueries: a capture contact for every one-step option and none for zero-step")


class CapturabilityModel(Strategy, ABC):
    """P(capturable) for a batch of capture problems.

    Capturable (§7.3): the centroidal optimizer of Ch. VI
    (:mod:`clamber.physics.centroidal`, Eqs. 6.3–6.5) finds a trajectory from
    ``(r₀, l₀, k₀)`` on the standing contacts (and, for a one-step option, the
    capture contact after a swing of 0.2, 0.4 or 0.6 s) that satisfies every
    constraint and ends with l = k = 0.

    Contract: one call per batch (all capture options and swing samples of an
    expansion at once), output ``(n,)`` in [0, 1], rows independent of the
    batch, deterministic; standing still on flat ground with zero momentum is
    zero-step capturable (P > 0.5).
    """

    @abstractmethod
    def probability(self, queries: CaptureQueries) -> np.ndarray:
        """``(n,)`` P(capturable) of each query."""
