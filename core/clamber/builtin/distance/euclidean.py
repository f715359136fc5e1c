"""Euclidean heuristic of Eq. 3.3."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from clamber.model.geometry import wrap_angle
from clamber.interfaces import Heuristic, StrategyConfig
from clamber.model.types import LEFT_FOOT, RIGHT_FOOT, State
from clamber.interfaces.options import option


@dataclass
class EuclideanConfig(StrategyConfig):
    """Options of Eq. 3.3.

    Attributes
    ----------
    w_theta, w_step
        The weights of Eq. 3.2 that this heuristic estimates (m/rad, m).
    step_max
        d_{e,i,max}: the longest translation of a foot in one action (m);
        ``None`` uses twice the robot's largest foot separation (a foot can
        swing from behind the standing foot to in front of it).
    goal_heading
        Goal orientation (rad) for h_θ; ``None`` (default) sets h_θ = 0, since
        the goal region of SPEC §1 has no orientation.
    admissible
        Subtract the goal tolerance (goal radius plus half the largest foot
        separation) from each foot distance so the estimate never exceeds the
        Eq. 3.2 cost to reach the goal region; ``False`` is the literal Eq. 3.3.
    """

    name: str = "euclidean"
    w_theta: float = option(0.3, ge=0)
    w_step: float = option(10.0, ge=0)
    step_max: float | None = option(None, gt=0)
    goal_heading: float | None = None
    admissible: bool = True


class Euclidean(Heuristic):
    """h(s) = w_θ h_θ + Σ_feet [h_e,i + w_s h_e,i / d_e,i,max] (Eq. 3.3).

    The sum runs over the feet: palms need not reach the goal region, so
    counting them would overestimate. With ``admissible`` (the default) it
    never overestimates the cost of Eq. 3.2.
    """

    Config = EuclideanConfig

    def __init__(self, config: EuclideanConfig, context) -> None:  # type: ignore[no-untyped-def]
        super().__init__(config, context)
        reach = context.robot.reach
        self.step_max = config.step_max or 2.0 * reach.foot_distance_max
        env = context.environment
        self.goal = env.goal.position
        self.radius = env.goal.radius
        self.slack = env.goal.radius + 0.5 * reach.foot_distance_max if config.admissible else 0.0

    @property
    def admissible(self) -> bool:  # type: ignore[override]
        return bool(self.config.admissible)  # type: ignore[attr-defined]

    def estimate(self, states: Sequence[State]) -> np.ndarray:
        config: EuclideanConfig = self.config  # type: ignore[assignment]
        feet = np.array([(s.stance.contacts[LEFT_FOOT].position, s.stance.contacts[RIGHT_FOOT].position)
                         for s in states]).reshape(len(states), 2, 3)
        h_e = np.maximum(np.linalg.norm(feet - self.goal, axis=2) - self.slack, 0.0)
        h = np.sum(h_e + config.w_step * h_e / self.step_max, axis=1)
        if config.admissible:
            # the feet mid-point moves half a foot translation per step: a bound that is
            # zero only inside the goal region (no plateau around it)
            mid = np.maximum(np.linalg.norm(feet.mean(axis=1) - self.goal, axis=1) - self.radius, 0.0)
            h = np.maximum(h, 2.0 * mid * (1.0 + config.w_step / self.step_max))
        if config.goal_heading is not None:
            headings = np.array([s.stance.heading for s in states])
            h += config.w_theta * np.abs(wrap_angle(headings - config.goal_heading))
        return h
