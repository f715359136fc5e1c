"""Independent re-checking of plan files (SPEC §2, ``clamber validate``).

Everything is recomputed from the plan's JSON and the environment it embeds
(``environment.document``) or one given explicitly, with the validator's own
computations — none of the planner's feasibility code (its support polygons,
its distance queries, its reach test) is used.

Two kinds of failure:

* :class:`~clamber.errors.InputError` — the document cannot be interpreted
  (:mod:`clamber.formats.plan_reader`): unreadable or invalid JSON, a missing or
  unknown ``format``, fields of the wrong type or length, NaN/inf, a non-unit
  quaternion, an invalid embedded environment, an unknown robot. The message
  names the file and the field (``stances[2].contacts.left_foot.quaternion``).
* :class:`Violation` — the document is readable but the plan breaks a rule.
  :func:`validate_plan` collects all of them in a :class:`ValidationReport`.

The checks (a violation's ``check``), by module:

:mod:`~clamber.validate.structure`
    ``structure`` (status / balance values, both feet in every stance, one
    transition per pair of stances), ``environment`` (sha256 of a given
    environment), ``start``, ``goal``.
:mod:`~clamber.validate.contacts`
    ``surface`` / ``contact`` / ``footprint`` / ``normal`` per contact;
    ``transition`` / ``alternation`` per transition (Ch. III §3.2).
:mod:`~clamber.validate.reach`
    ``reach``: the robot's loose kinematic bounds (Ch. III §3.3).
:mod:`~clamber.validate.balance`
    ``balance`` of a ``quasi-static`` plan: a contact-force LP (HiGHS) at each
    transition's two critical configurations.
:mod:`~clamber.validate.dynamics`
    ``dynamics`` of a ``dynamic`` plan: centroidal dynamics and friction cones.
:mod:`~clamber.validate.cost`
    ``cost``: transition costs and the plan's cost.
:mod:`~clamber.validate.collision`
    ``collision``: end-effector link boxes (python-fcl).
:mod:`~clamber.validate.reidentify`
    with ``contacts="geometry"``: each contact's ``surface`` found from its pose
    on the given environment (a plan made on an environment extracted by
    ``clamber surfaces``, validated against the original scene).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from clamber.errors import InputError
from clamber.formats.plan_reader import PLAN_FORMAT, check_plan_structure, load_plan_document, plan_environment
from clamber.model.robot import RobotModel, load_robot
from clamber.model.types import END_EFFECTORS, Environment
from clamber.validate.balance import check_quasi_static
from clamber.validate.collision import LinkCollision, check_collisions, collision_scene, link_collisions
from clamber.validate.contacts import check_contact, check_transitions
from clamber.validate.cost import check_costs
from clamber.validate.dynamics import check_dynamics
from clamber.validate.reach import check_reach
from clamber.validate.reidentify import CONTACT_MODES, reidentify
from clamber.validate.report import ValidationReport, Violation
from clamber.validate.structure import check_environment_hash, check_goal, check_header, check_start, read_stances


def validate_plan(document: dict[str, Any], environment: Environment | None = None,
                  robot: RobotModel | None = None, source: str = "plan",
                  contacts: str = "index") -> ValidationReport:
    """Re-check a plan document (SPEC §2) against its embedded or the given environment.

    Parameters
    ----------
    document
        The parsed plan JSON.
    environment
        Validate against this environment instead of ``environment.document``;
        a different ``environment.sha256`` is then a violation.
    robot
        Robot model (footprints, link boxes, reach bounds, CoM height); default
        ``load_robot(document["robot"]["name"])``.
    source
        Name for error messages (the plan file).
    contacts
        ``"index"``: a contact stands on the surface its ``surface`` index names.
        ``"geometry"``: the index (and the environment's hash) are ignored and
        each contact's surface is found from its pose
        (:mod:`clamber.validate.reidentify`); every other check then runs on
        that surface of ``environment``.

    Raises
    ------
    InputError
        The document is not an interpretable plan (see :func:`check_plan_structure`),
        its embedded environment is invalid, or its robot is unknown.
    """
    check_plan_structure(document, source)
    if contacts not in CONTACT_MODES:
        raise InputError(f"contacts={contacts!r} is not one of {list(CONTACT_MODES)}", source)
    report = ValidationReport()
    if environment is None:
        environment = plan_environment(document, source)
    elif contacts == "index":
        check_environment_hash(document, environment, report)
    robot_doc = document["robot"]
    if robot is None:
        try:
            robot = load_robot(robot_doc["name"])
        except InputError as exc:
            raise InputError(f"robot.name: {exc}", source) from None
    mass = float(robot_doc.get("mass", robot.mass))
    sizes = {ee: (float(robot.end_effectors[ee].size[0]), float(robot.end_effectors[ee].size[1]))
             for ee in END_EFFECTORS}
    for ee, spec in (robot_doc.get("end_effectors") or {}).items():
        if ee in sizes and "size" in spec:
            sizes[ee] = (float(spec["size"][0]), float(spec["size"][1]))

    stances = read_stances(document, sizes, report, source)
    unlocated: set[tuple[int, str]] = set()
    if contacts == "geometry":
        stances, unlocated = reidentify(stances, environment, report)
    check_header(document, stances, report)
    status, balance = document["status"], document.get("balance")
    if stances:
        check_start(stances[0], environment, report)
        if status == "success":
            check_goal(stances[-1], len(stances) - 1, environment, report)
    for i, stance in enumerate(stances):
        for ee, pc in stance.items():
            if (i, ee) not in unlocated:
                check_contact(i, ee, pc, environment, report)
    raw_transitions = document.get("transitions", [])
    check_transitions(stances, raw_transitions, report)
    check_reach(stances, robot, report)
    if balance == "quasi-static":
        recorded = [None if entry.get("com") is None else np.asarray(entry["com"], dtype=float)
                    for entry in document.get("stances", [])]
        check_quasi_static(stances, recorded, environment, robot, report)
    elif balance == "dynamic":
        report.count("dynamics")
        if document.get("dynamics") is None:
            report.add("dynamics", "balance is 'dynamic' but the plan has no dynamics block")
        else:
            check_dynamics(document["dynamics"], stances, environment, mass, report)
    check_costs(document, raw_transitions, status, report)
    check_collisions(stances, environment, robot, report)
    return report


__all__ = ["PLAN_FORMAT", "LinkCollision", "ValidationReport", "Violation", "check_plan_structure",
           "collision_scene", "link_collisions", "load_plan_document", "validate_plan"]
