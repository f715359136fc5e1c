"""Edge costs Δg(s, s') of transitions (Eq. 3.2, 6.6, 7.3)."""
from __future__ import annotations

from abc import abstractmethod
from typing import Sequence

import numpy as np

from clamber.interfaces.base import Strategy
from clamber.model.types import Transition


class EdgeCost(Strategy):
    """Cost terms of a batch of feasible transitions.

    The edge cost is the sum of the returned terms; each term is kept by name
    in the plan (``transitions[k].cost.terms``). Every term is ≥ 0.
    """

    @abstractmethod
    def terms(self, transitions: Sequence[Transition]) -> dict[str, np.ndarray]:
        """Named cost terms, each an array with one entry per transition."""
