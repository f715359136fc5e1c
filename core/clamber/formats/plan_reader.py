"""The one reader of plan files (SPEC §2): ``clamber validate``, ``clamber plot`` and plugins read plans here.

:func:`load_plan_document` reads a file and :func:`check_plan_structure`
checks that a parsed document is an interpretable ``clamber.plan/1`` document:
every field a reader uses has the right type and length, every number is
finite, every quaternion has unit length. A document that fails raises
:class:`~clamber.errors.InputError` naming the file and the field
(``stances[2].contacts.left_foot.quaternion``). Rules about the *values*
(status names, which end effectors a stance holds, balance, …) are
:func:`clamber.validate.validate_plan`'s violations, not reading errors.

:func:`plan_stances`, :func:`plan_footprint_sizes` and :func:`plan_environment`
turn a checked document into model objects.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from clamber.errors import InputError
from clamber.formats.plan import PLAN_FORMAT
from clamber.model.geometry import FloatArray
from clamber.model.types import Contact, Environment

QUATERNION_TOLERANCE = 1e-3
"""Largest deviation of a stored quaternion's norm from 1."""

__all__ = ["PLAN_FORMAT", "QUATERNION_TOLERANCE", "FieldReader", "check_plan_structure", "load_plan_document",
           "plan_environment", "plan_footprint_sizes", "plan_stances"]


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class FieldReader:
    """Typed field access that raises :class:`InputError` naming ``source`` and the field."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, message: str) -> InputError:
        return InputError(message, self.source)

    def mapping(self, value: Any, name: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(f"{name} must be a mapping, got {_short(value)}")
        return value

    def list(self, value: Any, name: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(f"{name} must be a list, got {_short(value)}")
        return value

    def text(self, value: Any, name: str) -> str:
        if not isinstance(value, str):
            raise self.fail(f"{name} must be text, got {_short(value)}")
        return value

    def number(self, value: Any, name: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(f"{name} must be a number, got {_short(value)}")
        if not math.isfinite(value):
            raise self.fail(f"{name} is not finite ({value!r})")
        return float(value)

    def integer(self, value: Any, name: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(f"{name} must be an integer, got {_short(value)}")
        return int(value)

    def vector(self, value: Any, length: int, name: str) -> FloatArray:
        if not isinstance(value, list) or len(value) != length:
            raise self.fail(f"{name} must be a list of {length} numbers, got {_short(value)}")
        return np.array([self.number(v, f"{name}[{i}]") for i, v in enumerate(value)])

    def series(self, value: Any, length: int, name: str) -> FloatArray:
        rows = self.list(value, name)
        out = np.zeros((len(rows), length))
        for i, row in enumerate(rows):
            out[i] = self.vector(row, length, f"{name}[{i}]")
        return out

    def quaternion(self, value: Any, name: str) -> FloatArray:
        q = self.vector(value, 4, name)
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise self.fail(f"{name} is not unit length (norm {norm:.4f}, tolerance {QUATERNION_TOLERANCE:g})")
        return q


def _check_robot(r: FieldReader, robot: Mapping[str, Any]) -> None:
    r.text(robot.get("name"), "robot.name")
    if "mass" in robot and r.number(robot["mass"], "robot.mass") <= 0:
        raise r.fail("robot.mass must be positive")
    for ee, spec in r.mapping(robot.get("end_effectors", {}), "robot.end_effectors").items():
        spec = r.mapping(spec, f"robot.end_effectors.{ee}")
        if "size" in spec and np.any(r.vector(spec["size"], 2, f"robot.end_effectors.{ee}.size") <= 0):
            raise r.fail(f"robot.end_effectors.{ee}.size must be positive")


def _check_stances(r: FieldReader, stances: Any) -> None:
    for i, stance in enumerate(r.list(stances, "stances")):
        where = f"stances[{i}]"
        stance = r.mapping(stance, where)
        for ee, contact in r.mapping(stance.get("contacts"), f"{where}.contacts").items():
            cw = f"{where}.contacts.{ee}"
            contact = r.mapping(contact, cw)
            r.vector(contact.get("position"), 3, f"{cw}.position")
            r.quaternion(contact.get("quaternion"), f"{cw}.quaternion")
            r.integer(contact.get("surface"), f"{cw}.surface")
        for key in ("com", "com_velocity"):
            if stance.get(key) is not None:
                r.vector(stance[key], 3, f"{where}.{key}")


def _check_transitions(r: FieldReader, transitions: Any) -> None:
    for i, transition in enumerate(r.list(transitions, "transitions")):
        where = f"transitions[{i}]"
        transition = r.mapping(transition, where)
        r.text(transition.get("end_effector"), f"{where}.end_effector")
        r.text(transition.get("type"), f"{where}.type")
        if "cost" in transition:
            cost = r.mapping(transition["cost"], f"{where}.cost")
            r.number(cost.get("total"), f"{where}.cost.total")
            if cost.get("terms") is not None:
                for name, value in r.mapping(cost["terms"], f"{where}.cost.terms").items():
                    r.number(value, f"{where}.cost.terms.{name}")


def _check_dynamics(r: FieldReader, dyn: Mapping[str, Any]) -> None:
    if r.number(dyn.get("dt"), "dynamics.dt") <= 0:
        raise r.fail("dynamics.dt must be positive")
    r.series(dyn.get("com"), 3, "dynamics.com")
    r.series(dyn.get("linear_momentum"), 3, "dynamics.linear_momentum")
    if dyn.get("angular_momentum") is not None:
        r.series(dyn["angular_momentum"], 3, "dynamics.angular_momentum")
    if dyn.get("forces") is None:
        raise r.fail("dynamics.forces is missing")
    for key in ("forces", "torques", "cop"):
        for ee, series in r.mapping(dyn.get(key) or {}, f"dynamics.{key}").items():
            r.series(series, 3, f"dynamics.{key}.{ee}")
    for t, s in enumerate(r.list(dyn.get("stance"), "dynamics.stance")):
        r.integer(s, f"dynamics.stance[{t}]")
    for t, names in enumerate(r.list(dyn.get("in_contact"), "dynamics.in_contact")):
        for j, name in enumerate(r.list(names, f"dynamics.in_contact[{t}]")):
            r.text(name, f"dynamics.in_contact[{t}][{j}]")


def check_plan_structure(document: Any, source: str = "plan") -> None:
    """Raise :class:`InputError` if ``document`` is not an interpretable ``clamber.plan/1`` document.

    Checks the format, the type and length of every field a reader uses,
    finiteness of every number, and unit quaternions.
    """
    r = FieldReader(source)
    doc = r.mapping(document, "the plan")
    fmt = doc.get("format")
    if fmt is None:
        raise r.fail(f"missing field 'format' (expected {PLAN_FORMAT!r})")
    if fmt != PLAN_FORMAT:
        raise r.fail(f"unknown format {fmt!r} (expected {PLAN_FORMAT!r})")
    if "status" not in doc:
        raise r.fail("missing field 'status'")
    r.text(doc["status"], "status")
    for key in ("message", "balance"):
        if doc.get(key) is not None:
            r.text(doc[key], key)
    _check_robot(r, r.mapping(doc.get("robot"), "robot"))
    env = r.mapping(doc.get("environment"), "environment")
    for key in ("sha256", "name"):
        if env.get(key) is not None:
            r.text(env[key], f"environment.{key}")
    if "document" in env:
        r.mapping(env["document"], "environment.document")
    _check_stances(r, doc.get("stances", []))
    _check_transitions(r, doc.get("transitions", []))
    for i, solution in enumerate(r.list(doc.get("solutions", []) or [], "solutions")):
        solution = r.mapping(solution, f"solutions[{i}]")
        if "cost" in solution:
            r.number(solution["cost"], f"solutions[{i}].cost")
    if doc.get("dynamics") is not None:
        _check_dynamics(r, r.mapping(doc["dynamics"], "dynamics"))
    if doc.get("guiding_path") is not None:   # Ch. V extension (clamber.formats.guiding_path)
        from clamber.formats.guiding_path import read_guiding_path

        read_guiding_path(doc, source)


def load_plan_document(path: str | Path) -> dict[str, Any]:
    """Read a plan file; raise :class:`InputError` naming the file if it is unreadable or malformed."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read plan file ({exc.strerror or exc})", str(path)) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not valid UTF-8 text ({exc.reason})", str(path)) from None
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON: {exc}", str(path)) from None
    check_plan_structure(document, str(path))
    return document


def plan_stances(document: Mapping[str, Any], source: str = "plan") -> list[dict[str, Contact]]:
    """The contacts of each ``stances[i]``, by end-effector name (in file order, unknown names kept).

    Only the ``stances`` field is checked (as :func:`check_plan_structure`
    does); a document without it has no stances.
    """
    raw = document.get("stances", [])
    _check_stances(FieldReader(source), raw)
    return [{str(ee): Contact.from_quaternion(str(ee), c["position"], c["quaternion"], c["surface"])
             for ee, c in entry["contacts"].items()} for entry in raw]


def plan_footprint_sizes(document: Mapping[str, Any], defaults: Mapping[str, tuple[float, float]],
                         source: str = "plan") -> dict[str, tuple[float, float]]:
    """Footprint ``(lx, ly)`` (m) per end effector: ``robot.end_effectors[ee].size`` over ``defaults``."""
    sizes = dict(defaults)
    robot = document.get("robot")
    if robot is None:
        return sizes
    r = FieldReader(source)
    for ee, spec in r.mapping(r.mapping(robot, "robot").get("end_effectors", {}), "robot.end_effectors").items():
        spec = r.mapping(spec, f"robot.end_effectors.{ee}")
        if "size" in spec:
            size = r.vector(spec["size"], 2, f"robot.end_effectors.{ee}.size")
            if np.any(size <= 0):
                raise r.fail(f"robot.end_effectors.{ee}.size must be positive")
            sizes[str(ee)] = (float(size[0]), float(size[1]))
    return sizes


def plan_environment(document: Mapping[str, Any], source: str = "plan") -> Environment:
    """The environment embedded in a checked plan (``environment.document``), validated (SPEC §1)."""
    from clamber.formats.environment import environment_from_document

    env_doc = document["environment"]
    if "document" not in env_doc:
        raise InputError("environment.document is missing (the plan embeds no environment; "
                         "give one explicitly)", source)
    return environment_from_document(env_doc["document"], source=f"{source}: environment.document",
                                     sha256=env_doc.get("sha256"))
