"""Contact transitions and whole contact sequences as timed phases of the core optimizer (§6.3, §6.7).

Timing (§6.7): every transition is a 1 s *shift* phase holding all contacts
of the parent stance, then a 1 s *swing* phase holding the support (the
parent minus the moving end effector; for ``add`` the whole parent, for
``break`` the child). A whole sequence ends with a 1 s phase holding the
last stance, with zero final velocity, so the robot comes to a stop with
every contact of its final stance down.

The CoM of a stance with no CoM state yet is the nominal one: the feet
mid-point raised by the robot's ``com_height``, at rest
(:func:`clamber.physics.centroidal.nominal_com`). The optimizer itself is the
core's :mod:`clamber.physics.centroidal`.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from clamber.model.robot import RobotModel
from clamber.model.types import ActionType, Environment, Stance
from clamber.physics.centroidal import (
    CentroidalProblem,
    OptimizerSettings,
    Phase,
    contact_specs,
    nominal_com,
)


def support(parent: Stance, child: Stance, end_effector: str, kind: ActionType) -> Stance:
    """Contacts held while ``end_effector`` moves (§6.7 swing phase)."""
    if kind is ActionType.ADD:
        return parent
    return parent.without(end_effector)


def _steps(duration: float, dt: float) -> int:
    return max(1, int(round(duration / dt)))


def transition_problem(parent: Stance, child: Stance, end_effector: str, kind: ActionType, robot: RobotModel,
                       com: np.ndarray | None, com_velocity: np.ndarray | None,
                       settings: OptimizerSettings, environment: Environment | None = None,
                       shift_time: float = 1.0, swing_time: float = 1.0) -> CentroidalProblem:
    """The optimization of one contact transition (no stop at the end)."""
    mu = settings.friction
    phases = [Phase(contact_specs(parent, robot, environment, mu), _steps(shift_time, settings.dt), 0),
              Phase(contact_specs(support(parent, child, end_effector, kind), robot, environment, mu),
                    _steps(swing_time, settings.dt), 0)]
    r0 = nominal_com(parent, robot) if com is None else np.asarray(com, dtype=float)
    v0 = np.zeros(3) if com_velocity is None else np.asarray(com_velocity, dtype=float)
    return CentroidalProblem(phases, robot.mass, r0, v0, nominal_com(child, robot), False, settings)


def sequence_problem(stances: Sequence[Stance], actions: Sequence[tuple[str, ActionType]], robot: RobotModel,
                     settings: OptimizerSettings, environment: Environment | None = None,
                     shift_time: float = 1.0, swing_time: float = 1.0,
                     final_time: float = 1.0) -> CentroidalProblem:
    """The optimization of a whole contact sequence, from rest at the nominal CoM to rest."""
    if len(actions) != len(stances) - 1:
        raise ValueError("one action per consecutive pair of stances")
    mu = settings.friction
    phases: list[Phase] = []
    for k, (end_effector, kind) in enumerate(actions):
        parent, child = stances[k], stances[k + 1]
        phases.append(Phase(contact_specs(parent, robot, environment, mu), _steps(shift_time, settings.dt), k))
        phases.append(Phase(contact_specs(support(parent, child, end_effector, kind), robot, environment, mu),
                            _steps(swing_time, settings.dt), k))
    last = len(stances) - 1
    phases.append(Phase(contact_specs(stances[-1], robot, environment, mu), _steps(final_time, settings.dt), last))
    return CentroidalProblem(phases, robot.mass, nominal_com(stances[0], robot), np.zeros(3),
                             nominal_com(stances[-1], robot), True, settings)
