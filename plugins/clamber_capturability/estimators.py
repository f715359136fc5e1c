"""Centroidal states along a contact transition, and the two estimators of §7.7 (Eqs. 7.4, 7.5).

The quasi-static planner carries no CoM or momentum, so this module gives
every transition ``ε(s, s')`` of a foot ``e`` (standing foot ``f``) the
centroidal states of a step cycle of ``SWING`` = 0.4 s swing followed by
``DOUBLE_SUPPORT`` = 0.6 s double support (§7.7):

* ``r(s)`` — the CoM at the start of the swing: the robot's nominal CoM over
  the support, i.e. the support feet's mean position raised by the robot's CoM
  height (over the standing foot during a foot step);
* ``l(s)`` — the momentum that brought it there, the CoM shift from the
  nominal CoM of the stance (feet mid-point + CoM height) to ``r(s)`` spread
  over the preceding double support: ``M (r(s) − r̄(s)) / 0.6`` (towards the
  standing foot: the "+y in the standing-foot frame" of §7.7);
* ``r(s')`` — the nominal CoM of the child stance ``r̄(s')``; the end of the
  swing is ``r_swing = 0.4 r(s') + 0.6 r(s)`` and ``l_swing = l(s')`` (Eq. 7.4's
  empirical choice), with ``l(s') = M (r(s') − r_swing) / 0.6``, the shift of
  the double support that follows.

Swing Phase Discretization (Eq. 7.4) checks ``n_t`` = 4 states
``(r_t, l_t)`` interpolated linearly between ``(r(s), l(s))`` and
``(r_swing, l_swing)`` (t = 0⁺, 0.1, 0.2, 0.3 s), each against the
disturbances of a 0.4/n_t s window. Worst-case CoM (Eq. 7.5) checks only
``(r(s), l(s))`` against those of the whole 0.4 s swing.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from clamber.model.robot import RobotModel
from clamber.model.types import FEET, LEFT_FOOT, RIGHT_FOOT, Stance, Transition

SWING = 0.4            # s, §7.7
DOUBLE_SUPPORT = 0.6   # s, §7.7
SWING_SAMPLES = 4      # n_t of Eq. 7.4
TIME_STEP = 0.1        # s, the evaluation's check interval (§7.8)
SWING_END_WEIGHT = 0.4  # r_swing = 0.4 r(s') + 0.6 r(s) (Eq. 7.4)
OTHER_FOOT = {LEFT_FOOT: RIGHT_FOOT, RIGHT_FOOT: LEFT_FOOT}


def nominal_com(stance: Stance, robot: RobotModel) -> np.ndarray:
    """r̄(s): the feet mid-point raised by the robot's CoM height (m)."""
    return stance.feet_midpoint + np.array([0.0, 0.0, robot.com_height])


def support_com(support: Stance, robot: RobotModel) -> np.ndarray:
    """The nominal CoM over a support: its feet's mean position + CoM height (m)."""
    feet = [support[f].position for f in FEET if f in support]
    return np.mean(np.asarray(feet, dtype=float), axis=0) + np.array([0.0, 0.0, robot.com_height])


@dataclass(frozen=True)
class StepCycle:
    """The centroidal states of one transition, or of ``T`` (arrays ``(T, 3)``; module docstring):
    r(s), l(s), r_swing, l_swing = l(s')."""

    com_start: np.ndarray
    momentum_start: np.ndarray
    com_swing: np.ndarray
    momentum_swing: np.ndarray
    com_child: np.ndarray
    rate: float
    """M / 0.6 s (kg/s): the momentum of one metre of CoM shift over a double support."""

    def swing_states(self, samples: int = SWING_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
        """``(n_t, 3)`` CoM and momentum of Eq. 7.4 (``(T, n_t, 3)`` for ``T`` transitions; t = 1..n_t; a
        single sample is the swing start)."""
        start, momentum = self.com_start[..., None, :], self.momentum_start[..., None, :]
        if samples == 1:
            return start, momentum
        a = (np.arange(samples) / (samples - 1))[:, None]
        return ((1 - a) * start + a * self.com_swing[..., None, :],
                (1 - a) * momentum + a * self.momentum_swing[..., None, :])

    def double_support_states(self, com_next: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """``(steps, 3)`` CoM and momentum every 0.1 s of the double support, from r_swing to ``com_next``."""
        a = (np.arange(steps) / steps)[:, None]
        momentum = self.rate * (np.asarray(com_next) - self.com_swing)
        return (1 - a) * self.com_swing + a * com_next, np.repeat(momentum[None], steps, axis=0)


def cycle_of(start: np.ndarray, parent_com: np.ndarray, child_com: np.ndarray, mass: float) -> StepCycle:
    """The :class:`StepCycle` of r(s) = ``start``, r̄(s) = ``parent_com``, r(s') = ``child_com`` (``(3,)`` or
    ``(T, 3)``), the module docstring's formulas."""
    rate = mass / DOUBLE_SUPPORT
    momentum_start = rate * (start - parent_com)
    swing = SWING_END_WEIGHT * child_com + (1.0 - SWING_END_WEIGHT) * start
    return StepCycle(start, momentum_start, swing, rate * (child_com - swing), child_com, rate)


def step_cycle(parent: Stance, support: Stance, child: Stance, robot: RobotModel) -> StepCycle:
    """The :class:`StepCycle` of a transition ``parent → child`` held on ``support``."""
    return cycle_of(support_com(support, robot), nominal_com(parent, robot), nominal_com(child, robot), robot.mass)


def transition_cycles(transitions: Sequence[Transition], robot: RobotModel) -> StepCycle:
    """The :class:`StepCycle` of ``T`` foot transitions at once (arrays ``(T, 3)``).

    The support of a foot step holds one foot, so r(s) is that foot's position + CoM height (what
    :func:`support_com` gives for it).
    """
    height = np.array([0.0, 0.0, robot.com_height])
    standing = np.array([t.parent.stance[OTHER_FOOT[t.action.end_effector]].position for t in transitions],
                        dtype=float).reshape(-1, 3)
    parents = np.array([t.parent.stance.feet_midpoint for t in transitions], dtype=float).reshape(-1, 3)
    children = np.array([t.child.stance.feet_midpoint for t in transitions], dtype=float).reshape(-1, 3)
    return cycle_of(standing + height, parents + height, children + height, robot.mass)


def check_arrays(cycles: StepCycle, estimator: str,
                 samples: int = SWING_SAMPLES) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The checked states of ``T`` transitions' cycles: ``swing`` (Eq. 7.4: ``n_t`` per transition, each
    over a 0.4/n_t s window) or ``worst_case`` (Eq. 7.5: the swing start over the whole 0.4 s).

    Returns
    -------
    transition, com, momentum, duration
        ``(c,)`` transition index, ``(c, 3)`` CoM and momentum of each check (a transition's checks in
        time order), and the window (s) every check is tested over.
    """
    count = len(cycles.com_start)
    if estimator == "worst_case":
        return np.arange(count), cycles.com_start, cycles.momentum_start, SWING
    coms, momenta = cycles.swing_states(samples)
    return (np.repeat(np.arange(count), coms.shape[1]), coms.reshape(-1, 3), momenta.reshape(-1, 3),
            SWING / samples)
