"""An example third-party clamber plugin (entry point ``example`` in group ``clamber.plugins``)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from clamber.hookspecs import hookimpl
from clamber.interfaces import EdgeCost, Heuristic, StrategyConfig
from clamber.model.types import State, Transition
from clamber.interfaces.options import option


@dataclass
class StraightLineConfig(StrategyConfig):
    """Options of ``straight_line``.

    Attributes
    ----------
    w_step
        Cost of one step (m), as in the edge cost it estimates.
    weight
        Inflation factor (1: admissible for Eq. 3.2 costs).
    """

    name: str = "straight_line"
    w_step: float = option(10.0, ge=0)
    weight: float = option(1.0, ge=1)


class StraightLine(Heuristic):
    """h = weight · 2 d (1 + w_s / d_max): the feet mid-point moves at most d_max / 2 per step."""

    Config = StraightLineConfig

    def __init__(self, config: StraightLineConfig, context) -> None:  # type: ignore[no-untyped-def]
        super().__init__(config, context)
        self.admissible = config.weight <= 1.0  # type: ignore[misc]
        self.step_max = 2.0 * context.robot.reach.foot_distance_max
        self.goal = context.environment.goal

    def estimate(self, states: Sequence[State]) -> np.ndarray:
        config: StraightLineConfig = self.config  # type: ignore[assignment]
        mid = np.array([s.stance.feet_midpoint for s in states]).reshape(-1, 3)
        d = np.maximum(np.linalg.norm(mid - self.goal.position, axis=1) - self.goal.radius, 0.0)
        return config.weight * 2.0 * d * (1.0 + config.w_step / self.step_max)


@dataclass
class TiltCostConfig(StrategyConfig):
    """Options of ``tilt``: ``w_tilt`` is the cost (m) per radian of surface tilt."""

    name: str = "tilt"
    w_tilt: float = option(1.0, ge=0)


class TiltCost(EdgeCost):
    """Term ``tilt`` = w_tilt × tilt (rad) of the surface the new contact lands on (0 for ``break``)."""

    Config = TiltCostConfig

    def terms(self, transitions: Sequence[Transition]) -> dict[str, np.ndarray]:
        surfaces = self.context.environment.surfaces
        tilt = np.array([surfaces[t.contact.surface].tilt if t.contact is not None else 0.0
                         for t in transitions])
        return {"tilt": self.config.w_tilt * tilt}  # type: ignore[attr-defined]


@hookimpl
def clamber_heuristics():  # type: ignore[no-untyped-def]
    return {"straight_line": StraightLine}


@hookimpl
def clamber_edge_costs():  # type: ignore[no-untyped-def]
    return {"tilt": TiltCost}


@hookimpl
def clamber_config_searchpath():  # type: ignore[no-untyped-def]
    return ["pkg://clamber_example.conf"]
