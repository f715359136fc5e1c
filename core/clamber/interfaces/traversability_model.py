"""Learned traversability of torso windows per direction and contact mode (Ch. V §5.4–5.6)."""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

from clamber.interfaces.base import Strategy
import numpy as np

from clamber.model.types import Environment


class TraversabilityModel(Strategy, ABC):
    """Predicts ``|Γ+|`` for torso windows: how many ways PFS can cross each window per direction and mode.

    A *window* is a torso pose ``(x, y, θ)`` (m, m, rad) and the inner quarter of
    the torso-transition ellipse about it (0.35 × 0.15 m semi-axes); a
    *direction* ``v`` is one of the guiding path's moves to a neighbouring cell;
    a *mode* is an index into :data:`clamber.interfaces.segmenter.CONTACT_MODES`.
    The label ``|Γ+|`` (Alg. 4) is the number of feasible start foot combinations
    at the window (the 57-step model of Eq. 5.5) from which PFS reaches the
    cell ``p + v`` with the mode's palms; the model predicts it from the
    window's features (Eqs. 5.6–5.7, Alg. 5: foot clearance over the step
    model A(v), palm clearance per torso quadrant), which it computes itself
    from the environment. The guiding path prices an edge with
    Δg_tr = exp(−``|Γ+|_pred``).

    Contract: batched over windows (one call per map), output ``(n, D, M)``
    finite and ≥ 0 in the label's units (a count, or its min–max-scaled value
    in [0, 1] where the model was trained on scaled labels), deterministic; a
    window with no foothold predicts ~0, a flat open floor the top of the
    regressor's range.

    Attributes
    ----------
    directions
        ``(D, 3)`` the moves ``v = (dx, dy, dθ)`` (m, m, rad) in the window's frame.
    """

    directions: ClassVar[np.ndarray] = np.zeros((0, 3))

    @abstractmethod
    def predict(self, environment: Environment, windows: np.ndarray) -> np.ndarray:
        """``(n, D, M)`` ``|Γ+|_pred`` of each window ``(n, 3)``, direction and mode."""
