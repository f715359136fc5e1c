"""Transition models: the successor candidates of a state (Ch. III §3.2, Fig. 3.1)."""
from __future__ import annotations

from abc import abstractmethod

from clamber.interfaces.base import Strategy
from clamber.model.types import State, Transition


class TransitionModel(Strategy):
    """Enumerates candidate transitions out of a state.

    Candidates are not yet checked for feasibility: feasibility checkers filter
    them, cheapest first. A model must never move the end effector that moved
    last (``state.last_moved``), and every child stance holds both feet.
    """

    @abstractmethod
    def candidates(self, state: State) -> list[Transition]:
        """All candidate transitions out of ``state`` (one expansion, evaluated as a batch)."""

    def stride_max(self) -> float | None:
        """An upper bound (m) on the XY distance from the standing foot to where a moved foot lands.

        ``None`` (the default) means no bound is declared. Heuristics use it to
        connect what one step can cross (``dijkstra_grid``) and to prove a
        goal unreachable only when it is declared.
        """
        return None
