"""Contact transitions and whole contact sequences as timed phases (§6.3, §6.7), and the SPEC §2 block.

Timing (§6.7): every transition is a 1 s *shift* phase holding all contacts
of the parent stance, then a 1 s *swing* phase holding the support (the
parent minus the moving end effector; for ``add`` the whole parent, for
``break`` the child). A whole sequence ends with a 1 s phase holding the
last stance, with zero final velocity, so the robot comes to a stop with
every contact of its final stance down.

The CoM of a stance with no CoM state yet is the nominal one: the feet
mid-point raised by the robot's ``com_height``, at rest.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from clamber.model.robot import RobotModel
from clamber.model.types import FEET, ActionType, Environment, Stance

from clamber_dynamics.optimizer import (
    CentroidalProblem,
    ContactSpec,
    DynamicsResult,
    OptimizerSettings,
    Phase,
)


def contact_specs(stance: Stance, robot: RobotModel, environment: Environment | None = None,
                  friction: float | None = None) -> tuple[ContactSpec, ...]:
    """The contacts of a stance for the optimizer; μ = min(``friction``, the surface's μ)."""
    out = []
    for c in stance:
        mu = friction
        if environment is not None and 0 <= c.surface < len(environment.surfaces):
            surface_mu = environment.surfaces[c.surface].friction
            mu = surface_mu if mu is None else min(mu, surface_mu)
        out.append(ContactSpec(c.end_effector, np.asarray(c.position, dtype=float), np.asarray(c.rotation),
                               tuple(robot.end_effectors[c.end_effector].size), c.end_effector in FEET, mu))
    return tuple(out)


def nominal_com(stance: Stance, robot: RobotModel) -> np.ndarray:
    """Feet mid-point + ``com_height`` along world Z (m)."""
    return stance.feet_midpoint + np.array([0.0, 0.0, robot.com_height])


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


def dynamics_document(result: DynamicsResult) -> dict[str, Any]:
    """The SPEC §2 ``dynamics`` block of a feasible result (per-step forces, one sample more of CoM/momenta)."""
    if not result.feasible or result.com is None or result.lmom is None or result.amom is None:
        raise ValueError("only a feasible result has a dynamics block")

    def rows(a: np.ndarray) -> list[list[float]]:
        return [[float(v) for v in row] for row in a]

    return {
        "dt": float(result.dt),
        "com": rows(result.com),
        "linear_momentum": rows(result.lmom),
        "angular_momentum": rows(result.amom),
        "forces": {ee: rows(v) for ee, v in result.forces.items()},
        "torques": {ee: rows(v) for ee, v in result.torques.items()},
        "cop": {ee: rows(v) for ee, v in result.cops.items()},
        "stance": [int(s) for s in result.labels],
        "in_contact": [list(names) for names in result.in_contact],
        "objective": float(result.objective),
        "objective_terms": {k: float(v) for k, v in result.terms.items()},
    }
