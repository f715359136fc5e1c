"""Contacts re-identified by geometry: validating a plan against another rendering of its scene.

A plan made on an environment *extracted* from real geometry (``clamber
surfaces``: a mesh, a depth-camera cloud, a height map) names the extracted
file's surface indices and hash. ``clamber validate plan.json env=ORIGINAL
contacts=geometry`` checks it against the scene as it really is: each contact
is given the surface of ``ORIGINAL`` it stands on, found from its pose alone —

* the surface plane passes within :data:`REIDENTIFY_DISTANCE` of the contact
  point, its normal within :data:`REIDENTIFY_ANGLE` of the contact's z axis,
* and the contact point projects inside the polygon;

of those, the one whose plane is nearest. The plan's own index is ignored. The
usual checks then run on the re-identified contacts against ``ORIGINAL`` with
their usual tolerances (:mod:`clamber.validate.contacts`: on the plane within
5 mm, footprint inside within 1 mm, normal within 1°; balance with the
original friction; collisions with the original surfaces, boxes and meshes), so
the search window above only decides *which* surface is meant, never whether
the contact is good. Nothing is repaired: a contact with no such surface is a
``surface`` violation naming the stance, the end effector and the nearest
surface, and its other per-contact checks are skipped.
"""
from __future__ import annotations

import math

import numpy as np

from clamber.model.types import Contact, Environment, Surface
from clamber.validate.report import ValidationReport
from clamber.validate.structure import PlanContact, PlanStance

CONTACT_MODES = ("index", "geometry")    # how a contact's surface is found: its index, or its pose
REIDENTIFY_DISTANCE = 0.02               # m, search window: contact point to the surface plane
REIDENTIFY_ANGLE = math.radians(10.0)    # rad, search window: contact z axis to the surface normal


def _angle(contact: Contact, surface: Surface) -> float:
    return math.acos(float(np.clip(contact.normal @ surface.normal, -1.0, 1.0)))


def locate(contact: Contact, env: Environment) -> int | None:
    """Index of the surface of ``env`` that ``contact`` stands on (module docstring), or ``None``."""
    best, best_distance = None, math.inf
    for surface in env.surfaces:
        distance = abs(float(surface.signed_distance(contact.position)))
        if distance > REIDENTIFY_DISTANCE or _angle(contact, surface) > REIDENTIFY_ANGLE:
            continue
        if float(surface.inside_margin(contact.position)) < 0.0:
            continue
        if distance < best_distance:
            best, best_distance = surface.index, distance
    return best


def nearest_description(contact: Contact, env: Environment) -> str:
    """Where the nearest surface of ``env`` is, for the message of an unlocated contact."""
    if not env.surfaces:
        return "the environment has no surfaces"

    def gap(surface: Surface) -> tuple[float, float, float]:
        distance = float(surface.signed_distance(contact.position))
        outside = max(0.0, -float(surface.inside_margin(contact.position)))
        return math.hypot(distance, outside), distance, outside
    surface = min(env.surfaces, key=lambda s: gap(s)[0])
    _, distance, outside = gap(surface)
    return (f"nearest is surface {surface.index}: {abs(distance):.3f} m {'above' if distance >= 0 else 'below'} "
            f"its plane, {outside:.3f} m outside its polygon, {math.degrees(_angle(contact, surface)):.1f}° "
            f"off its normal")


def reidentify(stances: list[PlanStance], env: Environment,
               report: ValidationReport) -> tuple[list[PlanStance], set[tuple[int, str]]]:
    """The stances with every contact's surface found by geometry, and the ``(stance, ee)`` found on none.

    Each contact is one ``surface`` check; one found on no surface is a
    violation (``stance 4, left_foot: lies on no surface of …``).
    """
    located: list[PlanStance] = []
    missing: set[tuple[int, str]] = set()
    for i, stance in enumerate(stances):
        found: PlanStance = {}
        for ee, pc in stance.items():
            c = pc.contact
            report.count("surface")
            index = locate(c, env)
            if index is None:
                report.add("surface", f"lies on no surface of {env.source} within "
                                      f"{REIDENTIFY_DISTANCE:g} m and {math.degrees(REIDENTIFY_ANGLE):g}° "
                                      f"({nearest_description(c, env)})", stance=i, end_effector=ee)
                missing.add((i, ee))
                index = -1
            found[ee] = PlanContact(Contact(c.end_effector, c.position, c.rotation, index), pc.size)
        located.append(found)
    return located, missing


__all__ = ["CONTACT_MODES", "REIDENTIFY_ANGLE", "REIDENTIFY_DISTANCE", "locate", "nearest_description",
           "reidentify"]
