"""Feasibility checkers: reject candidate transitions (Ch. III §3.3)."""
from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar, Sequence

from clamber.interfaces.base import Strategy
from clamber.model.types import Transition


class FeasibilityChecker(Strategy):
    """Rejects infeasible transitions; checkers run in order of ``cost_rank`` (cheapest first).

    Attributes
    ----------
    cost_rank
        Relative cost per candidate; the pipeline sorts checkers by it and a
        candidate stops at the first rejection.
    reasons
        The rejection reasons this checker can report (keys of ``stats.rejections``).
    """

    cost_rank: ClassVar[float] = 1.0
    reasons: ClassVar[tuple[str, ...]] = ()

    @abstractmethod
    def reject(self, transitions: Sequence[Transition]) -> list[str | None]:
        """For each transition, ``None`` if feasible, else the reason it is rejected."""
