"""Heuristics h(s): cost-to-go estimates (Eq. 3.3, 6.7)."""
from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar, Sequence

import numpy as np

from clamber.interfaces.base import Strategy
from clamber.model.types import State


class Heuristic(Strategy):
    """Estimates the cost from states to the goal region.

    ``admissible`` says whether the estimate never exceeds the true cost-to-go
    under the edge cost it is designed for (A* then returns optimal plans).
    """

    admissible: ClassVar[bool] = False

    @abstractmethod
    def estimate(self, states: Sequence[State]) -> np.ndarray:
        """Cost-to-go estimates (≥ 0; +inf for states that cannot reach the goal)."""
