"""Whole-body motion: a joint trajectory through a contact sequence (Ch. III §3.3, Ch. IV CES)."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Sequence

from clamber.interfaces.base import Strategy
import numpy as np

from clamber.model.types import Action, Stance


@dataclass
class JointTrajectory:
    """A generated trajectory, or where it failed.

    Attributes
    ----------
    status
        ``ok`` or ``failed``.
    failed_transition, reason, message
        For ``failed``: the index of the transition (``0`` also for the start
        stance), a reason code (``ik``, ``joint_limits``, ``balance``,
        ``env_collision``, ``self_collision`` …) and one human-readable line.
    q
        One configuration per frame (the generator's layout; root pose m and
        quaternion, joints rad), frames ``dt`` apart.
    transition
        Per frame, the transition it belongs to (``-1``: the initial frame).
    in_contact
        Per frame, the end effectors held on their contacts of stance
        ``max(transition, 0)`` (the moving one excluded during its swing).
    """

    status: str
    failed_transition: int | None = None
    reason: str | None = None
    message: str = ""
    q: list[np.ndarray] = field(default_factory=list)
    transition: list[int] = field(default_factory=list)
    in_contact: list[list[str]] = field(default_factory=list)


#: The ``reason`` of a trajectory stopped by its ``deadline`` (the sequence may still be feasible).
TIME_LIMIT = "time_limit"


class MotionGenerator(Strategy, ABC):
    """Turns a contact sequence into a checked joint trajectory (the plan's SPEC §2 ``trajectory``).

    Every frame holds the contacts it claims on their poses, within joint
    limits, balanced and free of collisions; the generator decides how (IK
    per frame for the kinematics plugin's interpolation, a whole-trajectory
    optimisation for Ch. IV's CES).

    Contract: for ``ok``, ``q``, ``transition`` and ``in_contact`` have one
    entry per frame, ``transition`` starts at ``-1`` and runs through every
    transition in order, each frame's contacts are a subset of its stance's;
    for ``failed``, ``failed_transition`` indexes ``actions`` (or is 0) and
    ``reason`` is set.
    """

    @abstractmethod
    def generate(self, stances: Sequence[Stance], actions: Sequence[Action],
                 deadline: float | None = None) -> JointTrajectory:
        """The trajectory through ``stances`` (``actions[k]`` leads from stance ``k`` to ``k + 1``).

        ``deadline`` is a :func:`time.monotonic` instant (``None``: none). Past
        it the generator stops within one of its own steps (a transition's
        frames, one sweep of an optimiser) with status ``failed``, reason
        :data:`TIME_LIMIT` and ``failed_transition`` the transition it had
        reached: a time limit is a stop, not a verdict on the sequence.
        """
