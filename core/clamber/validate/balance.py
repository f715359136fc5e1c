"""Quasi-static balance re-checked by a contact-force LP, independently of the planner (SPEC §2, Ch. III §3.3).

The claim of a ``quasi-static`` plan (SPEC §2, dissertation Ch. III §3.3):
during transition ``t`` the robot stands on the support S shared by stances
``t`` and ``t + 1``, and at both critical configurations — lift-off (stance
``t``) and touch-down (stance ``t + 1``) — some CoM ``c`` is in static
equilibrium on S:

    Σ_i f_i = M g e_z                       (force balance)
    Σ_i p_i × f_i = c × (M g e_z)           (moment balance, about one point)
    f_i in the Coulomb cone of its contact   (friction cones at the footprint corners p_i)

The planner decides this by computing the static-equilibrium polygon of S
(Bretl & Lall's iterative projection over 8-edge pyramids,
:mod:`clamber.physics.statics`) and a point-to-polygon distance. This module
decides it without any of that code: one feasibility LP per critical
configuration over the corner forces, solved by HiGHS
(:func:`scipy.optimize.linprog`), with

* at touch-down, the CoM stance ``t + 1`` records (``stances[t + 1].com``, the
  CoM when the stance is reached: a dynamic plan's first sample in it) when
  there is one;
* otherwise any CoM at the robot's height (``robot.com_height``) above the feet
  whose horizontal offset from the torso point of Eq. 3.1 (the feet mid-point)
  is at most ``robot.reach.com_offset_max`` — the humanoid's reachable CoM
  region. Lift-off always uses this: between reaching stance ``t`` and lifting
  off, the CoM shifts over the support while all of stance ``t`` holds it.

Discretisation, chosen so the validator never rejects what the planner
legitimately accepts and never accepts forces outside the true cone:

* each cone is the inscribed pyramid with :data:`CONE_EDGES` = 16 edges at
  angles ``2πk/16`` about the contact x axis. It contains the planner's 8-edge
  pyramid (its edges are 8 of these 16) and lies inside the exact cone;
* the disc ``|c_xy - torso| ≤ com_offset_max`` is replaced by the
  circumscribed regular :data:`DISC_SIDES`-gon, at most
  ``com_offset_max · (1/cos(π/64) - 1)`` = 0.34 mm (Talos) more generous.

Check ``balance``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linprog

from clamber.model.geometry import FloatArray
from clamber.model.robot import RobotModel
from clamber.model.types import FEET, Environment
from clamber.validate.report import ValidationReport
from clamber.validate.structure import PlanStance, friction_of, names, shared_support

CONE_EDGES = 16
"""Edges of each inscribed friction pyramid (a multiple of 8: it contains the planner's 8-edge pyramid,
:attr:`clamber.interfaces.PlanningContext.friction_edges`)."""
DISC_SIDES = 64
"""Sides of the polygon circumscribing the reachable CoM disc."""
OFFSET_TOLERANCE = 1e-6
"""Slack (m) on ``com_offset_max`` for the LP's own accuracy."""


def _corner_forces(support: PlanStance, env: Environment) -> tuple[FloatArray, FloatArray]:
    """Corner points (k×3, m) and the unit cone edges at them (k×3): column ``j`` of the force basis.

    Corners are the footprint rectangle ``(±lx/2, ±ly/2)`` in the contact frame;
    edges ``n + μ (cos θ x + sin θ y)`` normalised, ``θ = 2πj / CONE_EDGES``.
    """
    theta = 2.0 * math.pi * np.arange(CONE_EDGES) / CONE_EDGES
    points, edges = [], []
    for pc in support.values():
        c = pc.contact
        x_axis, y_axis, normal = c.rotation[:, 0], c.rotation[:, 1], c.rotation[:, 2]
        mu = friction_of(env, c.surface)
        rays = normal[None, :] + mu * (np.cos(theta)[:, None] * x_axis + np.sin(theta)[:, None] * y_axis)
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        hx, hy = 0.5 * pc.size[0], 0.5 * pc.size[1]
        for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
            corner = c.position + sx * hx * x_axis + sy * hy * y_axis
            points.append(np.repeat(corner[None, :], CONE_EDGES, axis=0))
            edges.append(rays)
    return np.vstack(points), np.vstack(edges)


def _equilibrium_rows(support: PlanStance, env: Environment, origin: FloatArray) -> FloatArray:
    """Rows (6×n) mapping edge magnitudes (per unit weight) to ``[Σ f; Σ (p - origin) × f]``."""
    points, edges = _corner_forces(support, env)
    return np.vstack([edges.T, np.cross(points - origin, edges).T])


def com_in_equilibrium(support: PlanStance, env: Environment, com: FloatArray) -> bool:
    """Whether the CoM ``com`` (3,) is in static equilibrium on ``support`` (LP feasibility, HiGHS)."""
    origin = np.asarray(com, dtype=float)
    rows = _equilibrium_rows(support, env, origin)
    wrench = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])        # gravity's moment vanishes about the CoM
    result = linprog(np.zeros(rows.shape[1]), A_eq=rows, b_eq=wrench, bounds=(0, None), method="highs")
    return result.status == 0


def reachable_equilibrium(support: PlanStance, env: Environment, torso_xy: FloatArray, height: float,
                          radius: float) -> bool:
    """Whether some CoM ``(x, y, height)`` within ``radius`` of ``torso_xy`` is in static equilibrium on ``support``.

    Variables: the edge magnitudes λ ≥ 0 and the CoM offset ``d = c_xy - torso_xy``.
    Moments are taken about ``o = (torso_xy, height)``: ``Σ (p - o) × f = d × e_z
    = (d_y, -d_x, 0)`` per unit weight; ``d`` lies in the circumscribed
    ``DISC_SIDES``-gon of radius ``radius + OFFSET_TOLERANCE``.
    """
    origin = np.array([float(torso_xy[0]), float(torso_xy[1]), float(height)])
    rows = _equilibrium_rows(support, env, origin)
    n = rows.shape[1]
    coupling = np.zeros((6, 2))
    coupling[3, 1] = -1.0                                   # τ_x - d_y = 0
    coupling[4, 0] = 1.0                                    # τ_y + d_x = 0
    a_eq = np.hstack([rows, coupling])
    b_eq = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    angles = 2.0 * math.pi * np.arange(DISC_SIDES) / DISC_SIDES
    a_ub = np.hstack([np.zeros((DISC_SIDES, n)), np.column_stack([np.cos(angles), np.sin(angles)])])
    b_ub = np.full(DISC_SIDES, radius + OFFSET_TOLERANCE)
    bounds = [(0.0, None)] * n + [(None, None)] * 2
    result = linprog(np.zeros(n + 2), A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds,
                     method="highs")
    return result.status == 0


def _torso_xy(stance: PlanStance) -> FloatArray:
    return 0.5 * (stance[FEET[0]].contact.position[:2] + stance[FEET[1]].contact.position[:2])


def _feet_height(stance: PlanStance) -> float:
    return 0.5 * float(stance[FEET[0]].contact.position[2] + stance[FEET[1]].contact.position[2])


def check_quasi_static(stances: list[PlanStance], recorded_com: list[FloatArray | None], env: Environment,
                       robot: RobotModel, report: ValidationReport) -> None:
    """``balance``: each transition's shared support holds a CoM at lift-off and at touch-down.

    Parameters
    ----------
    stances
        The plan's stances.
    recorded_com
        ``stances[i].com`` (3,) where the plan records it, else None (used at touch-down).
    env, robot
        Friction per surface; ``reach.com_offset_max`` and ``com_height``.
    report
        Receives one violation per failing critical configuration, naming the
        transition, the stance and the support.
    """
    limit = robot.reach.com_offset_max
    for t in range(len(stances) - 1):
        report.count("balance")
        support = shared_support(stances[t], stances[t + 1])
        if not support:
            report.add("balance", f"stances {t} and {t + 1} share no contact", transition=t)
            continue
        for s in (t, t + 1):
            stance = stances[s]
            moment = "lift-off" if s == t else "touch-down"
            com = recorded_com[s] if s == t + 1 else None
            if com is not None:
                if not com_in_equilibrium(support, env, com):
                    report.add("balance", f"at {moment}, the CoM {np.round(com, 3).tolist()} the stance records "
                                          f"is not in static equilibrium on the support {names(set(support))}",
                               stance=s, transition=t)
                continue
            if not all(f in stance for f in FEET):
                continue                                     # a structure violation already
            torso = _torso_xy(stance)
            if not reachable_equilibrium(support, env, torso, _feet_height(stance) + robot.com_height, limit):
                report.add("balance", f"at {moment}, no CoM within robot.reach.com_offset_max = {limit:g} m of "
                                      f"the torso point ({torso[0]:.3f}, {torso[1]:.3f}) is in static "
                                      f"equilibrium on the support {names(set(support))}", stance=s, transition=t)


__all__ = ["CONE_EDGES", "DISC_SIDES", "check_quasi_static", "com_in_equilibrium", "reachable_equilibrium"]
