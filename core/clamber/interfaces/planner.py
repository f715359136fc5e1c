"""Planners: pipelines that turn an environment into contact plans."""
from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass, field
from typing import Any

from clamber.interfaces.base import Strategy
from clamber.interfaces.search import SearchLimits
from clamber.model.types import Stance, Transition


@dataclass
class PlanStep:
    """A transition of the final plan with its named cost terms."""

    transition: Transition
    cost_terms: dict[str, float]


@dataclass
class PlanOutcome:
    """What a planner returns: status (SPEC §2), the stances and steps, anytime history, stats."""

    status: str
    message: str
    stances: list[Stance]
    steps: list[PlanStep]
    solutions: list[dict[str, float]]
    stats: dict[str, Any] = field(default_factory=dict)
    balance: str = "quasi-static"
    extra: dict[str, Any] = field(default_factory=dict)


class Planner(Strategy):
    """A planning pipeline (plain search, PFS ∥ RA race, segmented…)."""

    @abstractmethod
    def plan(self, limits: SearchLimits) -> PlanOutcome:
        """Plan from the environment's start stance to its goal region within ``limits``."""
