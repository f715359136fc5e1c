"""Heuristics h(s): cost-to-go estimates (Eq. 3.3, 6.7)."""
from __future__ import annotations

from abc import abstractmethod
from typing import TYPE_CHECKING, ClassVar, Sequence

import numpy as np

from clamber.interfaces.base import Strategy
from clamber.model.types import State

if TYPE_CHECKING:
    from clamber.interfaces.transition_model import TransitionModel


class Heuristic(Strategy):
    """Estimates the cost from states to the goal region.

    Attributes
    ----------
    admissible
        The estimate never exceeds the true cost-to-go under the edge cost it
        is designed for (A* then returns optimal plans).
    sound_infinity
        A value of +inf is a proof that the state cannot reach the goal under
        the transition model the heuristic is bound to (:meth:`bind`). Only
        then may a search prune a state for h = +inf, or end at once with
        ``exhausted`` when h(start) = +inf. For a heuristic that does not
        declare it (the default), +inf is a very large priority: such states
        are still expanded, after every state of finite h, so a search never
        reports "no plan exists" on a heuristic's unproven word. An admissible
        heuristic's +inf is sound by definition; declare both. A subclass may
        turn the flag into a property when soundness depends on its options
        (as ``admissible`` may).
    """

    admissible: ClassVar[bool] = False
    sound_infinity: ClassVar[bool] = False

    def bind(self, transitions: "TransitionModel") -> None:
        """Learn the transition model whose graph this heuristic estimates (called by the planner).

        Called once before the search; the default ignores it. A heuristic
        whose values or soundness depend on what one transition can reach
        (e.g. ``dijkstra_grid`` reads
        :meth:`~clamber.interfaces.TransitionModel.stride_max`) reads it here.
        """

    @abstractmethod
    def estimate(self, states: Sequence[State]) -> np.ndarray:
        """Cost-to-go estimates (≥ 0, never NaN; +inf for states that cannot reach the goal)."""
