"""Edge cost of Eq. 3.2: Δg(s, s') = d_e + w_θ d_θ + w_s."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from clamber.model.geometry import wrap_angle
from clamber.interfaces import EdgeCost, StrategyConfig
from clamber.model.types import ActionType, Transition
from clamber.interfaces.options import option


@dataclass
class DistanceCostConfig(StrategyConfig):
    """Weights of Eq. 3.2 (defaults of Ch. IV §4.6).

    Attributes
    ----------
    w_theta
        Weight of the robot-orientation change, m/rad (0.3).
    w_step
        Fixed cost of one transition, m (10).
    """

    name: str = "distance"
    w_theta: float = option(0.3, ge=0)
    w_step: float = option(10.0, ge=0)


class DistanceCost(EdgeCost):
    """Eq. 3.2 with terms ``distance`` (d_e, m), ``orientation`` (w_θ d_θ) and ``step`` (w_s).

    d_e is the translation of the moving end effector. For ``add`` it is the
    distance from the approximate shoulder point (Eq. 3.1) to the new palm
    contact (the palm leaves its resting pose near the shoulder); for
    ``break`` it is 0. d_θ is the change of the robot orientation, the mean
    feet heading.
    """

    Config = DistanceCostConfig

    def terms(self, transitions: Sequence[Transition]) -> dict[str, np.ndarray]:
        config: DistanceCostConfig = self.config  # type: ignore[assignment]
        robot = self.context.robot
        distance = np.zeros(len(transitions))
        turn = np.zeros(len(transitions))
        for i, t in enumerate(transitions):
            ee = t.action.end_effector
            parent, child = t.parent.stance, t.child.stance
            if t.action.type is ActionType.MOVE:
                distance[i] = float(np.linalg.norm(child[ee].position - parent[ee].position))
            elif t.action.type is ActionType.ADD:
                shoulder = robot.shoulder_points(parent.torso_pose(robot.torso_height))[ee]
                distance[i] = float(np.linalg.norm(child[ee].position - shoulder))
            turn[i] = abs(float(wrap_angle(child.heading - parent.heading)))
        return {"distance": distance, "orientation": config.w_theta * turn,
                "step": np.full(len(transitions), config.w_step)}
