"""Dynamic balance of a ``dynamic`` plan's ``dynamics`` block (SPEC §2; Ch. VI Eq. 6.1–6.2).

The samples obey the centroidal dynamics l = M dr/dt and dl/dt = M g + Σ f
(in the best-matching discretisation: forward, backward or trapezoidal; forces
per knot or per interval), forces are zero for end effectors not in contact,
inside the Coulomb cones of the contacts in contact, and a given CoP lies in its
footprint. Check ``dynamics``.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from clamber.model.geometry import FloatArray
from clamber.model.types import END_EFFECTORS, Environment
from clamber.validate.contacts import FOOTPRINT_TOLERANCE, ON_SURFACE_TOLERANCE
from clamber.validate.report import ValidationReport
from clamber.validate.structure import PlanStance, friction_of

GRAVITY = np.array([0.0, 0.0, -9.81])
DYNAMICS_RELATIVE_TOLERANCE = 2e-2       # of the largest magnitude in the series
DYNAMICS_ABSOLUTE_TOLERANCE = 1e-3       # kg m/s and N
ZERO_FORCE_TOLERANCE = 1e-3              # N
CONE_TOLERANCE = 1e-3                    # N, plus CONE_RELATIVE_TOLERANCE * |f|
CONE_RELATIVE_TOLERANCE = 1e-4
COP_TOLERANCE = 0.001                    # m


def _worst(errors: FloatArray) -> int:
    return int(np.argmax(errors))


def check_dynamics(dyn: Mapping[str, Any], stances: list[PlanStance], env: Environment,
                    mass: float, report: ValidationReport) -> None:
    dt = float(dyn["dt"])
    com = np.array(dyn["com"], dtype=float).reshape(-1, 3)
    lin = np.array(dyn["linear_momentum"], dtype=float).reshape(-1, 3)
    n = len(com)
    step_stance = [int(s) for s in dyn["stance"]]
    in_contact = [list(names) for names in dyn["in_contact"]]
    k = len(step_stance)

    report.count("dynamics")
    lengths = {"com": n, "linear_momentum": len(lin), "stance": k, "in_contact": len(in_contact)}
    if dyn.get("angular_momentum") is not None:
        lengths["angular_momentum"] = len(dyn["angular_momentum"])
    forces_raw: Mapping[str, Any] = dyn["forces"]
    for ee, series in forces_raw.items():
        lengths[f"forces.{ee}"] = len(series)
    problems = []
    if n == 0:
        problems.append("dynamics.com is empty")
    for key in ("linear_momentum", "angular_momentum"):
        if key in lengths and lengths[key] != n:
            problems.append(f"{key} has {lengths[key]} samples, com has {n}")
    if k not in (n, n - 1):
        problems.append(f"stance has {k} samples, expected {n} (one per sample) or {n - 1} (one per interval)")
    for key, value in lengths.items():
        if (key == "in_contact" or key.startswith("forces.")) and value != k:
            problems.append(f"{key} has {value} samples, stance has {k}")
    for key in ("torques", "cop"):
        for ee, series in (dyn.get(key) or {}).items():
            if len(series) != k:
                problems.append(f"{key}.{ee} has {len(series)} samples, stance has {k}")
    unknown = sorted(set(forces_raw) - set(END_EFFECTORS))
    if unknown:
        problems.append(f"forces of unknown end effector(s) {unknown}")
    if problems:
        report.add("dynamics", "inconsistent dynamics block: " + "; ".join(problems))
        return
    forces = {ee: np.array(series, dtype=float).reshape(-1, 3) for ee, series in forces_raw.items()}

    # stance indices
    report.count("dynamics")
    bad = [t for t, s in enumerate(step_stance) if not 0 <= s < len(stances)]
    if bad:
        report.add("dynamics", f"dynamics.stance[{bad[0]}] = {step_stance[bad[0]]} is not a stance index "
                               f"({len(bad)} such steps)")
        return
    if any(b < a for a, b in zip(step_stance, step_stance[1:])):
        report.add("dynamics", "dynamics.stance goes backwards")
    if step_stance and (step_stance[0] != 0 or step_stance[-1] != len(stances) - 1):
        report.add("dynamics", f"dynamics.stance runs from stance {step_stance[0]} to {step_stance[-1]}, "
                               f"not over the whole plan (0 to {len(stances) - 1})")

    # l = M dr/dt
    if n >= 2:
        report.count("dynamics")
        velocity_momentum = mass * np.diff(com, axis=0) / dt
        candidates = {"forward": lin[:-1], "backward": lin[1:], "trapezoidal": 0.5 * (lin[:-1] + lin[1:])}
        _check_rate("l = M dr/dt", "kg m/s", velocity_momentum, candidates,
                    scale=max(float(np.max(np.linalg.norm(lin, axis=1))),
                              float(np.max(np.linalg.norm(velocity_momentum, axis=1)))), report=report)

    # dl/dt = M g + sum f
    wrench = np.tile(mass * GRAVITY, (k, 1))
    for series in forces.values():
        wrench = wrench + series
    if n >= 2 and k >= 1:
        report.count("dynamics")
        rate = np.diff(lin, axis=0) / dt
        if k == n:
            candidates = {"forward": wrench[:-1], "backward": wrench[1:],
                          "trapezoidal": 0.5 * (wrench[:-1] + wrench[1:])}
        else:
            candidates = {"per-interval": wrench}
        _check_rate("dl/dt = M g + sum of forces", "N", rate, candidates,
                    scale=max(mass * float(np.linalg.norm(GRAVITY)),
                              float(np.max(np.linalg.norm(wrench, axis=1))),
                              float(np.max(np.linalg.norm(rate, axis=1)))), report=report)

    # forces: zero off contact, in the cone in contact; CoP in the footprint
    cops = {ee: np.array(series, dtype=float).reshape(-1, 3) for ee, series in (dyn.get("cop") or {}).items()}
    off: dict[str, list[tuple[int, float]]] = {}
    cone: dict[str, list[tuple[int, str, float]]] = {}
    cop_out: dict[str, list[tuple[int, float]]] = {}
    for t in range(k):
        stance = stances[step_stance[t]]
        active = set(in_contact[t])
        report.count("dynamics")
        for ee in sorted(active, key=lambda e: (e not in END_EFFECTORS, e)):
            if ee not in END_EFFECTORS:
                report.add("dynamics", f"dynamics.in_contact[{t}] names unknown end effector {ee!r}")
            elif ee not in stance:
                report.add("dynamics", f"in contact at step {t} but stance {step_stance[t]} does not hold it",
                           stance=step_stance[t], end_effector=ee)
        for ee, series in forces.items():
            f = series[t]
            magnitude = float(np.linalg.norm(f))
            if ee not in active:
                if magnitude > ZERO_FORCE_TOLERANCE:
                    off.setdefault(ee, []).append((t, magnitude))
                continue
            if ee not in stance:
                continue
            pc = stance[ee]
            normal = pc.contact.normal
            mu = friction_of(env, pc.contact.surface)
            fn = float(f @ normal)
            ft = float(np.linalg.norm(f - fn * normal))
            tol = CONE_TOLERANCE + CONE_RELATIVE_TOLERANCE * magnitude
            if fn < -tol:
                cone.setdefault(ee, []).append((t, f"normal component {fn:.3f} N < 0", -fn))
            elif ft > mu * fn + tol:
                cone.setdefault(ee, []).append(
                    (t, f"tangential {ft:.3f} N > μ·normal {mu * fn:.3f} N (μ = {mu:g})", ft - mu * fn))
            if ee in cops and fn > tol:
                local = (cops[ee][t] - pc.contact.position) @ pc.contact.rotation
                excess = max(abs(local[0]) - pc.size[0] / 2, abs(local[1]) - pc.size[1] / 2,
                             abs(local[2]) - ON_SURFACE_TOLERANCE + FOOTPRINT_TOLERANCE)
                if excess > COP_TOLERANCE:
                    cop_out.setdefault(ee, []).append((t, excess))
    for ee, items in off.items():
        t, magnitude = max(items, key=lambda item: item[1])
        report.add("dynamics", f"force {magnitude:.3f} N while not in contact at {len(items)} step(s) "
                               f"(worst step {t}; tolerance {ZERO_FORCE_TOLERANCE:g} N)",
                   stance=step_stance[t], end_effector=ee)
    for ee, cone_items in cone.items():
        t, what, _ = max(cone_items, key=lambda item: item[2])
        report.add("dynamics", f"force outside the friction cone at {len(cone_items)} step(s) "
                               f"(worst step {t}: {what})", stance=step_stance[t], end_effector=ee)
    for ee, items in cop_out.items():
        t, excess = max(items, key=lambda item: item[1])
        report.add("dynamics", f"CoP outside the footprint at {len(items)} step(s) "
                               f"(worst step {t}: {excess:.3f} m out)", stance=step_stance[t], end_effector=ee)


def _check_rate(name: str, unit: str, measured: FloatArray, candidates: Mapping[str, FloatArray],
                scale: float, report: ValidationReport) -> None:
    """``measured`` (finite differences) against the best-matching discretisation of the claimed series."""
    tolerance = max(DYNAMICS_ABSOLUTE_TOLERANCE, DYNAMICS_RELATIVE_TOLERANCE * scale)
    errors = {scheme: np.linalg.norm(measured - value, axis=1) for scheme, value in candidates.items()}
    scheme = min(errors, key=lambda s: float(np.max(errors[s])))
    error = errors[scheme]
    failing = int(np.sum(error > tolerance))
    if failing:
        t = _worst(error)
        report.add("dynamics", f"{name} fails at {failing} of {len(error)} interval(s) (best "
                               f"discretisation {scheme}; worst interval {t}: {error[t]:.3g} {unit} off, "
                               f"tolerance {tolerance:.3g} {unit})")



__all__ = ["check_dynamics"]
