"""Contacts and transitions (SPEC §2, Ch. III §3.2): each contact on its surface, one change per transition.

Checks ``surface`` / ``contact`` / ``footprint`` / ``normal`` per contact and
``structure`` / ``transition`` / ``alternation`` per transition.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from clamber.model.geometry import rectangle_corners
from clamber.model.types import END_EFFECTORS, FEET, Environment
from clamber.validate.report import ValidationReport
from clamber.validate.structure import PlanContact, PlanStance, same_pose

TRANSITION_TYPES = ("move", "add", "break")
ON_SURFACE_TOLERANCE = 0.005             # m, |signed distance| of a contact from its plane
FOOTPRINT_TOLERANCE = 0.001              # m, how far a footprint corner may stick out
NORMAL_TOLERANCE = math.radians(1.0)     # rad, contact z axis vs surface normal


def check_contact(i: int, ee: str, pc: PlanContact, env: Environment, report: ValidationReport) -> None:
    """The contact's surface exists, it lies on its plane, its footprint inside its polygon, z along the normal."""
    contact = pc.contact
    report.count("surface")
    if not 0 <= contact.surface < len(env.surfaces):
        report.add("surface", f"surface index {contact.surface} does not exist "
                              f"(the environment has {len(env.surfaces)})", stance=i, end_effector=ee)
        return
    surface = env.surfaces[contact.surface]
    report.count("contact")
    distance = float(surface.signed_distance(contact.position))
    if abs(distance) > ON_SURFACE_TOLERANCE:
        report.add("contact", f"contact {abs(distance):.3f} m {'above' if distance > 0 else 'below'} "
                              f"surface {surface.index} (tolerance {ON_SURFACE_TOLERANCE:g} m)",
                   stance=i, end_effector=ee)
    report.count("footprint")
    corners = contact.position + rectangle_corners(pc.size) @ contact.rotation.T
    margin = float(np.min(surface.inside_margin(corners)))
    if margin < -FOOTPRINT_TOLERANCE:
        report.add("footprint", f"footprint {pc.size[0]:g}x{pc.size[1]:g} m sticks {-margin:.3f} m out of "
                                f"surface {surface.index} (tolerance {FOOTPRINT_TOLERANCE:g} m)",
                   stance=i, end_effector=ee)
    report.count("normal")
    angle = math.acos(float(np.clip(contact.normal @ surface.normal, -1.0, 1.0)))
    if angle > NORMAL_TOLERANCE:
        report.add("normal", f"contact z axis is {math.degrees(angle):.1f}° off the normal of surface "
                             f"{surface.index} (tolerance {math.degrees(NORMAL_TOLERANCE):g}°)",
                   stance=i, end_effector=ee)


def changes(before: PlanStance, after: PlanStance) -> dict[str, str]:
    """End effector → what happened to it (``move`` / ``add`` / ``break``) between two stances."""
    changed: dict[str, str] = {}
    for ee in END_EFFECTORS:
        if ee in before and ee in after:
            if not same_pose(before[ee].contact, after[ee].contact):
                changed[ee] = "move"
        elif ee in after:
            changed[ee] = "add"
        elif ee in before:
            changed[ee] = "break"
    return changed


def check_transitions(stances: list[PlanStance], raw: list[Mapping[str, Any]], report: ValidationReport) -> None:
    """Each transition changes exactly the end effector it declares, as declared; no end effector acts twice in a row."""
    previous_actor: str | None = None
    for t in range(min(len(raw), max(len(stances) - 1, 0))):
        declared_ee, declared_type = raw[t]["end_effector"], raw[t]["type"]
        report.count("structure")
        if declared_ee not in END_EFFECTORS:
            report.add("structure", f"unknown end effector {declared_ee!r}", transition=t)
        if declared_type not in TRANSITION_TYPES:
            report.add("structure", f"type {declared_type!r} is not one of {list(TRANSITION_TYPES)}",
                       transition=t, end_effector=declared_ee)
        report.count("transition")
        changed = changes(stances[t], stances[t + 1])
        actor = declared_ee
        if not changed:
            report.add("transition", f"stances {t} and {t + 1} are identical (a transition changes exactly "
                                     f"one end effector)", transition=t)
        elif len(changed) > 1:
            report.add("transition", f"{len(changed)} end effectors change at once "
                                     f"({', '.join(f'{ee} {kind}' for ee, kind in changed.items())}); "
                                     f"a transition changes exactly one", transition=t)
        else:
            (actor, kind), = changed.items()
            if kind != "move" and actor in FEET:
                report.add("transition", f"a foot is never {'added' if kind == 'add' else 'broken'} "
                                         f"(only palms are added and broken)", transition=t,
                           end_effector=actor)
            if (actor, kind) != (declared_ee, declared_type):
                report.add("transition", f"declared '{declared_ee} {declared_type}' but stances {t}→{t + 1} "
                                         f"do '{actor} {kind}'", transition=t, end_effector=actor)
        report.count("alternation")
        if previous_actor is not None and actor == previous_actor:
            report.add("alternation", f"{actor} acts in transitions {t - 1} and {t} in a row "
                                      f"(the same end effector never moves twice in a row)",
                       transition=t, end_effector=actor)
        previous_actor = actor


__all__ = ["TRANSITION_TYPES", "changes", "check_contact", "check_transitions"]
