"""Planners: pipelines that turn an environment into contact plans."""
from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping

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
    """A planning pipeline (plain search, PFS ∥ RA race, segmented…).

    ``components`` names the config groups the planner is built with (each
    passed to ``__init__`` as a keyword argument, built once from the composed
    config); ``component_defaults`` gives, for a group the config leaves null
    (``plan_library``, ``motion_generator`` …), the registry name to build,
    so that ``planner=pfs_ra`` works alone and ``plan_library=NAME
    plan_library.path=…`` still overrides it. Through
    :attr:`PlanningContext.strategies` a planner builds further strategies
    by registry name (a segmented planner's per-segment planners).
    """

    components: ClassVar[tuple[str, ...]] = ()
    component_defaults: ClassVar[Mapping[str, str]] = {}

    @abstractmethod
    def plan(self, limits: SearchLimits) -> PlanOutcome:
        """Plan from the environment's start stance to its goal region within ``limits``."""
