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
        """The three terms of Eq. 3.2 for a batch, as array operations over it.

        The batch is gathered into arrays in one pass (the moving end
        effector's new position and where it left from, the parent and child
        headings); the shoulder point of an ``add`` is computed once per
        parent stance.
        """
        config: DistanceCostConfig = self.config  # type: ignore[assignment]
        robot = self.context.robot
        count = len(transitions)
        targets = np.zeros((count, 3))
        sources = np.zeros((count, 3))
        headings = np.zeros((count, 2))
        shoulders: dict[int, dict[str, np.ndarray]] = {}
        for i, t in enumerate(transitions):
            ee, kind = t.action.end_effector, t.action.type
            parent, child = t.parent.stance, t.child.stance
            headings[i] = child.heading, parent.heading
            if kind is ActionType.MOVE:
                targets[i] = child.contacts[ee].position
                sources[i] = parent.contacts[ee].position
            elif kind is ActionType.ADD:
                points = shoulders.get(id(parent))
                if points is None:
                    points = shoulders[id(parent)] = robot.shoulder_points(parent.torso_pose(robot.torso_height))
                targets[i] = child.contacts[ee].position
                sources[i] = points[ee]
        delta = targets - sources   # 0 for a break
        distance = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        turn = np.abs(wrap_angle(headings[:, 0] - headings[:, 1]))
        return {"distance": distance, "orientation": config.w_theta * turn,
                "step": np.full(count, config.w_step)}
