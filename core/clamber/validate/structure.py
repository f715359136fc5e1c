"""The plan as the validator reads it, and the rules on its values: status, stances, start, goal (SPEC §2).

The document has passed :func:`clamber.formats.plan_reader.check_plan_structure`;
here every stance becomes ``{end effector: PlanContact}`` (the contact and the
footprint size the plan's robot block gives it), and the checks ``structure``,
``environment``, ``start`` and ``goal`` run.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from clamber.formats.plan_reader import plan_stances
from clamber.model.geometry import FloatArray
from clamber.model.types import END_EFFECTORS, FEET, Contact, Environment
from clamber.validate.report import ValidationReport

#: ``library_exhausted``: a plan library's planner tried every candidate it retrieved (Ch. IV Alg. 3): no plan
STATUSES = ("success", "no_plan", "timeout", "error", "library_exhausted")
BALANCE_CRITERIA = ("quasi-static", "dynamic")
START_POSITION_TOLERANCE = 1e-3          # m
START_ANGLE_TOLERANCE = 1e-3             # rad
GOAL_TOLERANCE = 1e-9                    # m, numerical slack on goal.radius
SAME_POSE_POSITION = 1e-6                # m, "unchanged" contact
SAME_POSE_ANGLE = 1e-6                   # rad


@dataclass(frozen=True)
class PlanContact:
    """One contact of a plan stance and its footprint ``(lx, ly)`` (m)."""

    contact: Contact
    size: tuple[float, float]


PlanStance = dict[str, PlanContact]


def rotation_angle(a: FloatArray, b: FloatArray) -> float:
    """Angle (rad) of the rotation between two frames."""
    return float(Rotation.from_matrix(a.T @ b).magnitude())


def same_pose(a: Contact, b: Contact) -> bool:
    """Whether two contacts are the same (surface, 1 µm, 1 µrad): the contact is held, not moved."""
    return (a.surface == b.surface
            and float(np.linalg.norm(a.position - b.position)) <= SAME_POSE_POSITION
            and rotation_angle(a.rotation, b.rotation) <= SAME_POSE_ANGLE)


def names(ees: Sequence[str] | set[str]) -> str:
    """``{left_foot, right_hand}`` in the canonical end-effector order."""
    ordered = [ee for ee in END_EFFECTORS if ee in ees] + sorted(set(ees) - set(END_EFFECTORS))
    return "{" + ", ".join(ordered) + "}" if ordered else "{}"


def shared_support(before: PlanStance, after: PlanStance) -> PlanStance:
    """Contacts held with the same pose in both stances: what carries the robot during the transition."""
    return {ee: pc for ee, pc in before.items() if ee in after and same_pose(pc.contact, after[ee].contact)}


def friction_of(env: Environment, surface: int) -> float:
    """Coulomb coefficient of a surface (the environment's default for an unknown index)."""
    return env.surfaces[surface].friction if 0 <= surface < len(env.surfaces) else env.friction


def read_stances(document: Mapping[str, Any], sizes: Mapping[str, tuple[float, float]],
                 report: ValidationReport, source: str) -> list[PlanStance]:
    """The plan's stances; unknown end effectors and stances without both feet are ``structure`` violations."""
    stances: list[PlanStance] = []
    for i, contacts in enumerate(plan_stances(document, source)):
        report.count("structure")
        parsed: PlanStance = {}
        for ee, contact in contacts.items():
            if ee not in END_EFFECTORS:
                report.add("structure", f"unknown end effector {ee!r} (known: {list(END_EFFECTORS)})",
                           stance=i, end_effector=ee)
                continue
            parsed[ee] = PlanContact(contact, sizes[ee])
        missing = [f for f in FEET if f not in parsed]
        if missing:
            report.add("structure", f"the stance lacks {', '.join(missing)} (every stance holds both feet)",
                       stance=i, end_effector=missing[0] if len(missing) == 1 else None)
        stances.append(parsed)
    return stances


def check_header(document: Mapping[str, Any], stances: list[PlanStance], report: ValidationReport) -> None:
    """``status`` and ``balance`` values, and one transition per pair of consecutive stances."""
    status = document["status"]
    report.count("structure")
    if status not in STATUSES:
        report.add("structure", f"status {status!r} is not one of {list(STATUSES)}")
    balance = document.get("balance")
    report.count("structure")
    if balance is None:
        report.add("structure", f"balance is missing (one of {list(BALANCE_CRITERIA)})")
    elif balance not in BALANCE_CRITERIA:
        report.add("structure", f"balance {balance!r} is not one of {list(BALANCE_CRITERIA)}")
    report.count("structure")
    if status == "success" and not stances:
        report.add("structure", "a success plan holds no stances")
    expected = max(len(stances) - 1, 0)
    transitions = document.get("transitions", [])
    if len(transitions) != expected:
        report.add("structure", f"{len(transitions)} transitions for {len(stances)} stances "
                                f"(expected {expected})")


def check_environment_hash(document: Mapping[str, Any], environment: Environment,
                           report: ValidationReport) -> None:
    """The plan's ``environment.sha256`` is that of the environment given explicitly."""
    report.count("environment")
    plan_sha = document["environment"].get("sha256")
    if plan_sha is not None and plan_sha != environment.sha256:
        report.add("environment", f"environment sha256 differs: the plan's is {plan_sha[:12]}…, "
                                  f"{environment.source}'s is {environment.sha256[:12]}…")


def check_start(first: PlanStance, env: Environment, report: ValidationReport) -> None:
    """The first stance is the environment's start (same end effectors, 1 mm, 1 mrad)."""
    report.count("start")
    expected, actual = set(env.start.end_effectors), set(first)
    if expected != actual:
        report.add("start", f"the first stance holds {names(actual)}, the environment's start "
                            f"holds {names(expected)}", stance=0)
    for ee in sorted(expected & actual, key=END_EFFECTORS.index):
        report.count("start")
        want, got = env.start[ee], first[ee].contact
        offset = float(np.linalg.norm(got.position - want.position))
        angle = rotation_angle(want.rotation, got.rotation)
        if offset > START_POSITION_TOLERANCE:
            report.add("start", f"position {offset:.4f} m from the environment's start "
                                f"(tolerance {START_POSITION_TOLERANCE:g} m)", stance=0, end_effector=ee)
        if angle > START_ANGLE_TOLERANCE:
            report.add("start", f"orientation {angle:.4f} rad from the environment's start "
                                f"(tolerance {START_ANGLE_TOLERANCE:g} rad)", stance=0, end_effector=ee)


def check_goal(last: PlanStance, index: int, env: Environment, report: ValidationReport) -> None:
    """A ``success`` plan's last stance has its feet mid-point in the goal sphere."""
    report.count("goal")
    if not all(f in last for f in FEET):
        return
    mid = 0.5 * (last[FEET[0]].contact.position + last[FEET[1]].contact.position)
    distance = float(np.linalg.norm(mid - env.goal.position))
    if distance > env.goal.radius + GOAL_TOLERANCE:
        report.add("goal", f"status is success but the feet mid-point is {distance:.3f} m from "
                           f"the goal (radius {env.goal.radius:g} m)", stance=index)


__all__ = ["BALANCE_CRITERIA", "STATUSES", "PlanContact", "PlanStance", "check_environment_hash", "check_goal",
           "check_header", "check_start", "friction_of", "names", "read_stances", "rotation_angle", "same_pose",
           "shared_support"]
