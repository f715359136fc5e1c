"""Motion-quality measures of an optimized centroidal trajectory (the quantities of Fig. 6.9, §6.7.3–6.7.4).

Works on the SPEC §2 ``dynamics`` block (a dict, as written in a plan file or
returned by :func:`clamber.physics.centroidal.dynamics_document`) together with
the plan's stances, so the same code measures a plan read from disk and a
trajectory just optimized (:func:`result_metrics`). Units are the block's, SI:

* ``lmom`` — ‖l_t‖, linear momentum (kg m/s), over the ``T + 1`` samples;
* ``lmom_rate`` — ‖l_{t+1} − l_t‖ / dt (N), over the ``T`` steps;
* ``amom`` — ‖k_t‖, angular momentum about the CoM (kg m²/s), ``T + 1`` samples;
* ``amom_rate`` — ‖k_{t+1} − k_t‖ / dt (N m), ``T`` steps;
* ``cop_clearance`` — per *contact-step* (a time step ``t`` and an end effector
  in ``in_contact[t]``): the distance (m) of the contact's CoP to the nearest
  edge of its footprint rectangle, ``min(l_x/2 − |z_x|, l_y/2 − |z_y|)`` with
  ``z = R_eᵀ (cop − c_e)`` the CoP in the contact frame of the pose the
  contact has in stance ``stance[t]`` (``c_e`` its footprint centre, ``R_e``
  its frame, ``l_x, l_y`` the robot's footprint size). The optimizer keeps
  ``|z| ≤ l/2``, so the clearance lies in ``[0, min(l_x, l_y)/2]``; a CoP at
  the centre of a Talos foot (0.20 × 0.12 m) has clearance 0.06 m.

Each measure is reported as ``{"mean", "max"}`` (momenta and rates) or
``{"mean", "min"}`` (clearance, with ``"n"`` the number of contact-steps and
``"edge_fraction"`` the share of them whose clearance is below
``edge_tolerance``, 1 mm by default: the optimizer's CoP limits are often
active somewhere, which makes the minimum 0 for most motions).
The block's ``cop`` is in the world frame (SPEC §2; ``DynamicsResult.cops``).
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from clamber.formats.plan import stance_from_document
from clamber.model.robot import RobotModel
from clamber.model.types import Stance
from clamber.physics.centroidal import DynamicsResult, dynamics_document


def _pose(stance: Stance | Mapping[str, Any], end_effector: str) -> tuple[np.ndarray, np.ndarray]:
    """(footprint centre, rotation world←contact) of ``end_effector`` in a Stance or a plan-file stance."""
    contact = (stance if isinstance(stance, Stance) else stance_from_document(stance))[end_effector]
    return np.asarray(contact.position, dtype=float), np.asarray(contact.rotation, dtype=float)


def _norm_stats(samples: np.ndarray) -> dict[str, float]:
    norms = np.linalg.norm(samples, axis=1)
    return {"mean": float(norms.mean()), "max": float(norms.max())}


def _clearance_stats(clearance: np.ndarray, edge_tolerance: float) -> dict[str, Any]:
    if not clearance.size:
        return {"mean": float("nan"), "min": float("nan"), "n": 0, "edge_fraction": float("nan")}
    return {"mean": float(clearance.mean()), "min": float(clearance.min()), "n": int(clearance.size),
            "edge_fraction": float(np.mean(clearance < edge_tolerance))}


def cop_clearances(dynamics: Mapping[str, Any], stances: Sequence[Stance | Mapping[str, Any]],
                   sizes: Mapping[str, Sequence[float]]) -> np.ndarray:
    """Clearance (m) of every contact-step, in time order (end effectors sorted by name within a step)."""
    out = []
    for t, names in enumerate(dynamics["in_contact"]):
        stance = stances[int(dynamics["stance"][t])]
        for ee in sorted(names):
            centre, rotation = _pose(stance, ee)
            z = rotation.T @ (np.asarray(dynamics["cop"][ee][t], dtype=float) - centre)
            half = 0.5 * np.asarray(sizes[ee], dtype=float)
            out.append(float(np.min(half - np.abs(z[:2]))))
    return np.asarray(out)


def trajectory_metrics(dynamics: Mapping[str, Any], stances: Sequence[Stance | Mapping[str, Any]],
                       sizes: Mapping[str, Sequence[float]], edge_tolerance: float = 1e-3) -> dict[str, Any]:
    """Mean/max of ‖l‖, ‖l̇‖, ‖k‖, ‖k̇‖ and mean/min CoP clearance (see the module docstring).

    ``sizes`` maps each end effector to its footprint ``(l_x, l_y)`` (m), e.g.
    ``{n: e.size for n, e in robot.end_effectors.items()}``.
    """
    dt = float(dynamics["dt"])
    lmom = np.asarray(dynamics["linear_momentum"], dtype=float).reshape(-1, 3)
    amom = np.asarray(dynamics["angular_momentum"], dtype=float).reshape(-1, 3)
    clearance = cop_clearances(dynamics, stances, sizes)
    return {
        "lmom": _norm_stats(lmom),
        "lmom_rate": _norm_stats(np.diff(lmom, axis=0) / dt),
        "amom": _norm_stats(amom),
        "amom_rate": _norm_stats(np.diff(amom, axis=0) / dt),
        "cop_clearance": _clearance_stats(clearance, edge_tolerance),
    }


def robot_sizes(robot: RobotModel) -> dict[str, tuple[float, float]]:
    """Footprint ``(l_x, l_y)`` (m) of every end effector of ``robot`` (what the optimizer constrains)."""
    return {name: tuple(float(v) for v in spec.size) for name, spec in robot.end_effectors.items()}  # type: ignore[misc]


def result_metrics(result: DynamicsResult, stances: Sequence[Stance], robot: RobotModel) -> dict[str, Any]:
    """:func:`trajectory_metrics` of a feasible :class:`DynamicsResult` of ``sequence_problem(stances, …)``."""
    return trajectory_metrics(dynamics_document(result), stances, robot_sizes(robot))


__all__ = ["cop_clearances", "result_metrics", "robot_sizes", "trajectory_metrics"]
