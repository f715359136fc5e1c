"""Independent re-checking of plan files (SPEC §2, ``clamber validate``).

Everything here is recomputed from the plan's JSON and the environment it
embeds (``environment.document``) or one given explicitly; nothing is taken
from the planner's internal state.

Two kinds of failure:

* :class:`~clamber.errors.InputError` — the document cannot be interpreted:
  unreadable or invalid JSON, a missing or unknown ``format``, fields of the
  wrong type or length, NaN/inf, a non-unit quaternion, an invalid embedded
  environment, an unknown robot. The message names the file and the field
  (``stances[2].contacts.left_foot.quaternion``).
* :class:`Violation` — the document is readable but the plan breaks a rule of
  SPEC §2. :func:`validate_plan` collects all of them in a :class:`ValidationReport`.

Checks (the ``check`` of a violation):

``structure``
    ``status`` / ``balance`` / transition ``type`` values, ``len(transitions) ==
    len(stances) - 1``, known end-effector names, both feet in every stance.
``environment``
    The plan's ``environment.sha256`` equals that of an explicitly given environment.
``start`` / ``goal``
    The first stance equals the environment's start (1 mm, 1e-3 rad, same end
    effectors); a ``success`` plan's last stance has its feet mid-point within
    ``goal.radius`` (3-D) of ``goal.position``.
``surface`` / ``contact`` / ``footprint`` / ``normal``
    Each contact's surface index exists; its position is on the surface plane
    (5 mm); its footprint rectangle lies inside the polygon (1 mm); its frame's
    z axis is the surface normal (1°).
``transition`` / ``alternation``
    Consecutive stances differ in exactly one end effector, in the way the
    transition declares (``move`` / ``add`` a palm / ``break`` a palm); the same
    end effector never acts twice in a row (Ch. III §3.2).
``balance``
    ``quasi-static``: the support shared by consecutive stances has a non-empty
    static-equilibrium CoM region within ``robot.reach.com_offset_max`` of the
    torso point (feet mid-point XY, Eq. 3.1) of both stances.
``dynamics``
    ``dynamic``: the ``dynamics`` block obeys l = M dr/dt and dl/dt = M g + Σ f,
    forces are zero off contact and inside the Coulomb cones in contact.
``cost``
    Transition costs are finite, non-negative and equal the sum of their terms;
    the last ``solutions`` entry of a ``success`` plan equals the plan's cost.
``collision``
    The link box of each contact (``robot.end_effectors[ee].link_box`` standing
    on the footprint) touches no other surface, no obstacle and no other link box
    (:func:`link_collisions`).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from clamber.errors import InputError
from clamber.model.geometry import FloatArray, quaternion_to_matrix, rectangle_corners
from clamber.model.robot import RobotModel, load_robot
from clamber.model.types import END_EFFECTORS, FEET, Contact, Environment, Stance

PLAN_FORMAT = "clamber.plan/1"
STATUSES = ("success", "no_plan", "timeout", "error")
BALANCE_CRITERIA = ("quasi-static", "dynamic")
TRANSITION_TYPES = ("move", "add", "break")
GRAVITY = np.array([0.0, 0.0, -9.81])

QUATERNION_TOLERANCE = 1e-3
START_POSITION_TOLERANCE = 1e-3          # m
START_ANGLE_TOLERANCE = 1e-3             # rad
GOAL_TOLERANCE = 1e-9                    # m, numerical slack on goal.radius
ON_SURFACE_TOLERANCE = 0.005             # m, |signed distance| of a contact from its plane
FOOTPRINT_TOLERANCE = 0.001              # m, how far a footprint corner may stick out
NORMAL_TOLERANCE = math.radians(1.0)     # rad, contact z axis vs surface normal
SAME_POSE_POSITION = 1e-6                # m, "unchanged" contact
SAME_POSE_ANGLE = 1e-6                   # rad
COST_RELATIVE_TOLERANCE = 1e-6
SOLUTION_COST_RELATIVE_TOLERANCE = 1e-4
DYNAMICS_RELATIVE_TOLERANCE = 2e-2       # of the largest magnitude in the series
DYNAMICS_ABSOLUTE_TOLERANCE = 1e-3       # kg m/s and N
ZERO_FORCE_TOLERANCE = 1e-3              # N
CONE_TOLERANCE = 1e-3                    # N, plus CONE_RELATIVE_TOLERANCE * |f|
CONE_RELATIVE_TOLERANCE = 1e-4
COP_TOLERANCE = 0.001                    # m
COLLISION_MARGIN = 0.005                 # m, link boxes start this far above their footprint


# --------------------------------------------------------------------------- report


@dataclass(frozen=True)
class Violation:
    """One broken rule: where (stance / transition index, end effector), which check, and why."""

    stance: int | None
    transition: int | None
    end_effector: str | None
    check: str
    message: str

    def location(self) -> str:
        parts = []
        if self.stance is not None:
            parts.append(f"stance {self.stance}")
        if self.transition is not None:
            parts.append(f"transition {self.transition}")
        if self.end_effector is not None:
            parts.append(self.end_effector)
        return ", ".join(parts) if parts else "plan"

    def __str__(self) -> str:
        return f"{self.location()}: {self.message}"


@dataclass
class ValidationReport:
    """All violations found, and how many individual checks of each kind ran."""

    violations: list[Violation] = field(default_factory=list)
    checked: dict[str, int] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def failed_checks(self) -> set[str]:
        """The ``check`` names that have at least one violation."""
        return {v.check for v in self.violations}

    def summary(self) -> str:
        """One line per violation (``stance 3, left_foot: contact 0.100 m off surface 0 …``); '' when ok."""
        return "\n".join(str(v) for v in self.violations)

    # internal helpers
    def count(self, check: str, n: int = 1) -> None:
        self.checked[check] = self.checked.get(check, 0) + n

    def add(self, check: str, message: str, *, stance: int | None = None, transition: int | None = None,
            end_effector: str | None = None) -> None:
        self.violations.append(Violation(stance, transition, end_effector, check, message))


# --------------------------------------------------------------------------- structure (InputError)


class _Reader:
    """Type checks that raise :class:`InputError` naming ``source`` and the field."""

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


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_plan_structure(document: Any, source: str = "plan") -> None:
    """Raise :class:`InputError` if ``document`` is not an interpretable ``clamber.plan/1`` document.

    Checks the format, the type and length of every field the validator reads,
    finiteness of every number, and unit quaternions. Rules about *values*
    (status names, stance contents, …) are :func:`validate_plan`'s violations.
    """
    r = _Reader(source)
    doc = r.mapping(document, "the plan")
    fmt = doc.get("format")
    if fmt is None:
        raise r.fail(f"missing field 'format' (expected {PLAN_FORMAT!r})")
    if fmt != PLAN_FORMAT:
        raise r.fail(f"unknown format {fmt!r} (expected {PLAN_FORMAT!r})")
    if "status" not in doc:
        raise r.fail("missing field 'status'")
    r.text(doc["status"], "status")
    if "message" in doc and doc["message"] is not None:
        r.text(doc["message"], "message")
    if "balance" in doc:
        r.text(doc["balance"], "balance")

    robot = r.mapping(doc.get("robot"), "robot")
    r.text(robot.get("name"), "robot.name")
    if "mass" in robot:
        if r.number(robot["mass"], "robot.mass") <= 0:
            raise r.fail("robot.mass must be positive")
    if "end_effectors" in robot:
        for ee, spec in r.mapping(robot["end_effectors"], "robot.end_effectors").items():
            spec = r.mapping(spec, f"robot.end_effectors.{ee}")
            if "size" in spec:
                size = r.vector(spec["size"], 2, f"robot.end_effectors.{ee}.size")
                if np.any(size <= 0):
                    raise r.fail(f"robot.end_effectors.{ee}.size must be positive")

    env = r.mapping(doc.get("environment"), "environment")
    if "sha256" in env and env["sha256"] is not None:
        r.text(env["sha256"], "environment.sha256")
    if "name" in env and env["name"] is not None:
        r.text(env["name"], "environment.name")
    if "document" in env:
        r.mapping(env["document"], "environment.document")

    for i, stance in enumerate(r.list(doc.get("stances", []), "stances")):
        where = f"stances[{i}]"
        stance = r.mapping(stance, where)
        contacts = r.mapping(stance.get("contacts"), f"{where}.contacts")
        for ee, contact in contacts.items():
            cw = f"{where}.contacts.{ee}"
            contact = r.mapping(contact, cw)
            r.vector(contact.get("position"), 3, f"{cw}.position")
            r.quaternion(contact.get("quaternion"), f"{cw}.quaternion")
            r.integer(contact.get("surface"), f"{cw}.surface")
        for key in ("com", "com_velocity"):
            if key in stance and stance[key] is not None:
                r.vector(stance[key], 3, f"{where}.{key}")

    for i, transition in enumerate(r.list(doc.get("transitions", []), "transitions")):
        where = f"transitions[{i}]"
        transition = r.mapping(transition, where)
        r.text(transition.get("end_effector"), f"{where}.end_effector")
        r.text(transition.get("type"), f"{where}.type")
        if "cost" in transition:
            cost = r.mapping(transition["cost"], f"{where}.cost")
            r.number(cost.get("total"), f"{where}.cost.total")
            if "terms" in cost and cost["terms"] is not None:
                for name, value in r.mapping(cost["terms"], f"{where}.cost.terms").items():
                    r.number(value, f"{where}.cost.terms.{name}")

    for i, solution in enumerate(r.list(doc.get("solutions", []) or [], "solutions")):
        solution = r.mapping(solution, f"solutions[{i}]")
        if "cost" in solution:
            r.number(solution["cost"], f"solutions[{i}].cost")

    if doc.get("dynamics") is not None:
        _check_dynamics_structure(r, r.mapping(doc["dynamics"], "dynamics"))


def _check_dynamics_structure(r: _Reader, dyn: Mapping[str, Any]) -> None:
    if r.number(dyn.get("dt"), "dynamics.dt") <= 0:
        raise r.fail("dynamics.dt must be positive")
    r.series(dyn.get("com"), 3, "dynamics.com")
    r.series(dyn.get("linear_momentum"), 3, "dynamics.linear_momentum")
    if dyn.get("angular_momentum") is not None:
        r.series(dyn["angular_momentum"], 3, "dynamics.angular_momentum")
    for key in ("forces", "torques", "cop"):
        if dyn.get(key) is None:
            if key == "forces":
                raise r.fail("dynamics.forces is missing")
            continue
        for ee, series in r.mapping(dyn[key], f"dynamics.{key}").items():
            r.series(series, 3, f"dynamics.{key}.{ee}")
    for t, s in enumerate(r.list(dyn.get("stance"), "dynamics.stance")):
        r.integer(s, f"dynamics.stance[{t}]")
    for t, names in enumerate(r.list(dyn.get("in_contact"), "dynamics.in_contact")):
        for j, name in enumerate(r.list(names, f"dynamics.in_contact[{t}]")):
            r.text(name, f"dynamics.in_contact[{t}][{j}]")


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


# --------------------------------------------------------------------------- parsed plan


@dataclass(frozen=True)
class _PlanContact:
    contact: Contact
    size: tuple[float, float]


def _rotation_angle(a: FloatArray, b: FloatArray) -> float:
    return float(Rotation.from_matrix(a.T @ b).magnitude())


def _same_pose(a: Contact, b: Contact) -> bool:
    return (a.surface == b.surface
            and float(np.linalg.norm(a.position - b.position)) <= SAME_POSE_POSITION
            and _rotation_angle(a.rotation, b.rotation) <= SAME_POSE_ANGLE)


def _footprint_corners(contact: Contact, size: Sequence[float]) -> FloatArray:
    return contact.position + rectangle_corners((float(size[0]), float(size[1]))) @ contact.rotation.T


def _names(ees: Sequence[str] | set[str]) -> str:
    ordered = [ee for ee in END_EFFECTORS if ee in ees] + sorted(set(ees) - set(END_EFFECTORS))
    return "{" + ", ".join(ordered) + "}" if ordered else "{}"


# --------------------------------------------------------------------------- validation


def validate_plan(document: dict[str, Any], environment: Environment | None = None,
                  robot: RobotModel | None = None, source: str = "plan") -> ValidationReport:
    """Re-check a plan document (SPEC §2) against its embedded or the given environment.

    Parameters
    ----------
    document
        The parsed plan JSON.
    environment
        Validate against this environment instead of ``environment.document``;
        a different ``environment.sha256`` is then a violation.
    robot
        Robot model (footprints, link boxes, reach bounds); default
        ``load_robot(document["robot"]["name"])``.
    source
        Name for error messages (the plan file).

    Raises
    ------
    InputError
        The document is not an interpretable plan (see :func:`check_plan_structure`),
        its embedded environment is invalid, or its robot is unknown.
    """
    check_plan_structure(document, source)
    report = ValidationReport()
    doc = document
    robot_doc = doc["robot"]
    env_doc = doc["environment"]

    # --- environment and robot
    if environment is None:
        if "document" not in env_doc:
            raise InputError("environment.document is missing (the plan embeds no environment; "
                             "give one explicitly)", source)
        environment = _environment_from_plan(env_doc, source)
    else:
        report.count("environment")
        plan_sha = env_doc.get("sha256")
        if plan_sha is not None and plan_sha != environment.sha256:
            report.add("environment", f"environment sha256 differs: the plan's is {plan_sha[:12]}…, "
                                      f"{environment.source}'s is {environment.sha256[:12]}…")
    if robot is None:
        try:
            robot = load_robot(robot_doc["name"])
        except InputError as exc:
            raise InputError(f"robot.name: {exc}", source) from None
    mass = float(robot_doc.get("mass", robot.mass))
    sizes = {ee: tuple(float(v) for v in robot.end_effectors[ee].size) for ee in END_EFFECTORS}
    for ee, spec in (robot_doc.get("end_effectors") or {}).items():
        if ee in sizes and "size" in spec:
            sizes[ee] = tuple(float(v) for v in spec["size"])

    # --- structure values
    status = doc["status"]
    report.count("structure")
    if status not in STATUSES:
        report.add("structure", f"status {status!r} is not one of {list(STATUSES)}")
    balance = doc.get("balance")
    report.count("structure")
    if balance is None:
        report.add("structure", f"balance is missing (one of {list(BALANCE_CRITERIA)})")
    elif balance not in BALANCE_CRITERIA:
        report.add("structure", f"balance {balance!r} is not one of {list(BALANCE_CRITERIA)}")

    raw_stances = doc.get("stances", [])
    raw_transitions = doc.get("transitions", [])
    stances: list[dict[str, _PlanContact]] = []
    for i, raw in enumerate(raw_stances):
        parsed: dict[str, _PlanContact] = {}
        report.count("structure")
        for ee, entry in raw["contacts"].items():
            if ee not in END_EFFECTORS:
                report.add("structure", f"unknown end effector {ee!r} (known: {list(END_EFFECTORS)})",
                           stance=i, end_effector=ee)
                continue
            contact = Contact.from_quaternion(ee, entry["position"], entry["quaternion"], entry["surface"])
            parsed[ee] = _PlanContact(contact, sizes[ee])
        missing = [f for f in FEET if f not in parsed]
        if missing:
            report.add("structure", f"the stance lacks {', '.join(missing)} (every stance holds both feet)",
                       stance=i, end_effector=missing[0] if len(missing) == 1 else None)
        stances.append(parsed)

    report.count("structure")
    if status == "success" and not stances:
        report.add("structure", "a success plan holds no stances")
    expected = max(len(stances) - 1, 0)
    if len(raw_transitions) != expected:
        report.add("structure", f"{len(raw_transitions)} transitions for {len(stances)} stances "
                                f"(expected {expected})")

    # --- start and goal
    if stances:
        _check_start(stances[0], environment, report)
        if status == "success":
            report.count("goal")
            if all(f in stances[-1] for f in FEET):
                mid = 0.5 * (stances[-1][FEET[0]].contact.position + stances[-1][FEET[1]].contact.position)
                distance = float(np.linalg.norm(mid - environment.goal.position))
                if distance > environment.goal.radius + GOAL_TOLERANCE:
                    report.add("goal", f"status is success but the feet mid-point is {distance:.3f} m from "
                                       f"the goal (radius {environment.goal.radius:g} m)",
                               stance=len(stances) - 1)

    # --- contacts
    for i, stance in enumerate(stances):
        for ee, pc in stance.items():
            _check_contact(i, ee, pc, environment, report)

    # --- transitions
    _check_transitions(stances, raw_transitions, report)

    # --- balance
    if balance == "quasi-static":
        _check_quasi_static(stances, environment, robot, mass, report)
    elif balance == "dynamic":
        report.count("dynamics")
        if doc.get("dynamics") is None:
            report.add("dynamics", "balance is 'dynamic' but the plan has no dynamics block")
        else:
            _check_dynamics(doc["dynamics"], stances, environment, mass, report)

    # --- cost
    _check_costs(doc, raw_transitions, status, report)

    # --- collisions
    _check_collisions(stances, environment, robot, report)
    return report


def _environment_from_plan(env_doc: Mapping[str, Any], source: str) -> Environment:
    from clamber.formats.environment import environment_from_document

    return environment_from_document(env_doc["document"], source=f"{source}: environment.document",
                                     sha256=env_doc.get("sha256"))


def _check_start(first: dict[str, _PlanContact], env: Environment, report: ValidationReport) -> None:
    report.count("start")
    expected, actual = set(env.start.end_effectors), set(first)
    if expected != actual:
        report.add("start", f"the first stance holds {_names(actual)}, the environment's start "
                            f"holds {_names(expected)}", stance=0)
    for ee in sorted(expected & actual, key=END_EFFECTORS.index):
        report.count("start")
        want, got = env.start[ee], first[ee].contact
        offset = float(np.linalg.norm(got.position - want.position))
        angle = _rotation_angle(want.rotation, got.rotation)
        if offset > START_POSITION_TOLERANCE:
            report.add("start", f"position {offset:.4f} m from the environment's start "
                                f"(tolerance {START_POSITION_TOLERANCE:g} m)", stance=0, end_effector=ee)
        if angle > START_ANGLE_TOLERANCE:
            report.add("start", f"orientation {angle:.4f} rad from the environment's start "
                                f"(tolerance {START_ANGLE_TOLERANCE:g} rad)", stance=0, end_effector=ee)


def _check_contact(i: int, ee: str, pc: _PlanContact, env: Environment, report: ValidationReport) -> None:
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
    margin = float(np.min(surface.inside_margin(_footprint_corners(contact, pc.size))))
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


def _changes(before: dict[str, _PlanContact], after: dict[str, _PlanContact]) -> dict[str, str]:
    """End effector → what happened to it (``move`` / ``add`` / ``break``) between two stances."""
    changed: dict[str, str] = {}
    for ee in END_EFFECTORS:
        if ee in before and ee in after:
            if not _same_pose(before[ee].contact, after[ee].contact):
                changed[ee] = "move"
        elif ee in after:
            changed[ee] = "add"
        elif ee in before:
            changed[ee] = "break"
    return changed


def _check_transitions(stances: list[dict[str, _PlanContact]], raw: list[Mapping[str, Any]],
                       report: ValidationReport) -> None:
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
        changed = _changes(stances[t], stances[t + 1])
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


def _support(before: dict[str, _PlanContact], after: dict[str, _PlanContact]) -> dict[str, _PlanContact]:
    """Contacts present with the same pose in both stances: what holds the robot during the transition."""
    return {ee: pc for ee, pc in before.items() if ee in after and _same_pose(pc.contact, after[ee].contact)}


def _friction(env: Environment, surface: int) -> float:
    return env.surfaces[surface].friction if 0 <= surface < len(env.surfaces) else env.friction


def _torso_xy(stance: dict[str, _PlanContact]) -> FloatArray | None:
    if not all(f in stance for f in FEET):
        return None
    return 0.5 * (stance[FEET[0]].contact.position[:2] + stance[FEET[1]].contact.position[:2])


def _check_quasi_static(stances: list[dict[str, _PlanContact]], env: Environment, robot: RobotModel,
                        mass: float, report: ValidationReport) -> None:
    from clamber.physics.statics import contact_patch, polygon_distance, static_equilibrium_polygon

    limit = robot.reach.com_offset_max
    for t in range(len(stances) - 1):
        report.count("balance")
        support = _support(stances[t], stances[t + 1])
        if not support:
            report.add("balance", f"stances {t} and {t + 1} share no contact", transition=t)
            continue
        patches = [contact_patch(pc.contact.position, pc.contact.rotation, pc.size,
                                 _friction(env, pc.contact.surface)) for pc in support.values()]
        polygon = static_equilibrium_polygon(patches, mass=mass)
        if len(polygon) == 0:
            report.add("balance", f"the support {_names(set(support))} admits no static equilibrium",
                       transition=t)
            continue
        for s in (t, t + 1):
            torso = _torso_xy(stances[s])
            if torso is None:
                continue
            distance = float(polygon_distance(polygon, torso))
            if distance > limit:
                report.add("balance", f"the torso point of stance {s} is {distance:.3f} m from the "
                                      f"static-equilibrium region of the support {_names(set(support))} "
                                      f"(limit robot.reach.com_offset_max = {limit:g} m)", transition=t)


def _worst(errors: FloatArray) -> int:
    return int(np.argmax(errors))


def _check_dynamics(dyn: Mapping[str, Any], stances: list[dict[str, _PlanContact]], env: Environment,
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
            mu = _friction(env, pc.contact.surface)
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


def _check_costs(doc: Mapping[str, Any], raw: list[Mapping[str, Any]], status: str,
                 report: ValidationReport) -> None:
    total_cost = 0.0
    for t, transition in enumerate(raw):
        report.count("cost")
        cost = transition.get("cost")
        if cost is None:
            report.add("cost", "the transition has no cost", transition=t)
            continue
        total = float(cost["total"])
        total_cost += total
        if not math.isfinite(total):
            report.add("cost", f"cost.total {total!r} is not finite", transition=t)
        elif total < 0:
            report.add("cost", f"cost.total {total:g} is negative", transition=t)
        terms = cost.get("terms")
        if terms:
            summed = float(sum(terms.values()))
            if abs(summed - total) > COST_RELATIVE_TOLERANCE * max(1.0, abs(total)):
                report.add("cost", f"cost.total {total:g} differs from the sum of its terms {summed:g}",
                           transition=t)
    solutions = doc.get("solutions") or []
    if status == "success" and solutions and "cost" in solutions[-1]:
        report.count("cost")
        claimed = float(solutions[-1]["cost"])
        if abs(claimed - total_cost) > SOLUTION_COST_RELATIVE_TOLERANCE * max(1.0, abs(total_cost)):
            report.add("cost", f"the last solution's cost {claimed:g} differs from the sum of the "
                               f"transition costs {total_cost:g}")


# --------------------------------------------------------------------------- collisions


@dataclass(frozen=True)
class LinkCollision:
    """An end effector's link box touching something it must not.

    ``kind`` is ``surface`` (``other`` = surface index), ``obstacle`` (obstacle
    index) or ``link`` (the other end effector's name).
    """

    end_effector: str
    kind: str
    other: int | str

    def describe(self) -> str:
        what = {"surface": "surface", "obstacle": "obstacle", "link": "the link box of"}[self.kind]
        return f"link box touches {what} {self.other}"


def _link_box_object(contact: Contact, link_box: Sequence[float], margin: float) -> Any:
    import fcl

    lx, ly, lz = (float(v) for v in link_box)
    height = max(lz - margin, 1e-4)
    centre = contact.position + contact.rotation @ np.array([0.0, 0.0, margin + height / 2.0])
    return fcl.CollisionObject(fcl.Box(lx, ly, height), fcl.Transform(contact.rotation, centre))


def _surface_object(vertices: FloatArray) -> Any:
    import fcl

    vertices = np.asarray(vertices, dtype=float)
    triangles = np.array([[0, i, i + 1] for i in range(1, len(vertices) - 1)], dtype=np.int32)
    mesh = fcl.BVHModel()
    mesh.beginModel(len(vertices), len(triangles))
    mesh.addSubModel(vertices, triangles)
    mesh.endModel()
    return fcl.CollisionObject(mesh, fcl.Transform())


def _collide(a: Any, b: Any) -> bool:
    import fcl

    return fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()) > 0


def collision_scene(env: Environment) -> tuple[list[Any], list[Any]]:
    """fcl objects of the environment's surfaces (triangle meshes) and obstacles (boxes), by index."""
    import fcl

    surfaces = [_surface_object(s.vertices) for s in env.surfaces]
    obstacles = [fcl.CollisionObject(fcl.Box(*(float(v) for v in o.size)),
                                     fcl.Transform(quaternion_to_matrix(o.quaternion),
                                                   np.asarray(o.center, dtype=float)))
                 for o in env.obstacles]
    return surfaces, obstacles


def link_collisions(stance: Stance, env: Environment, robot: RobotModel, margin: float = COLLISION_MARGIN,
                    scene: tuple[list[Any], list[Any]] | None = None) -> list[LinkCollision]:
    """Collisions of the stance's end-effector link boxes (python-fcl).

    Each contact's link box (``robot.end_effectors[ee].link_box``: footprint
    length, width, height) stands on the footprint along the contact z axis,
    starting ``margin`` above it so that resting on a surface (its own or a
    coplanar neighbour) is no collision. It must not touch any surface other
    than its own, any obstacle, or another contact's link box. ``scene`` is
    :func:`collision_scene` of ``env``, to build it once for many stances.
    """
    boxes = {c.end_effector: _link_box_object(c, robot.end_effectors[c.end_effector].link_box, margin)
             for c in stance}
    surfaces, obstacles = scene if scene is not None else collision_scene(env)
    found: list[LinkCollision] = []
    names = list(boxes)
    for ee in names:
        own = stance[ee].surface
        for s, obj in enumerate(surfaces):
            if s != own and _collide(boxes[ee], obj):
                found.append(LinkCollision(ee, "surface", s))
        for o, obj in enumerate(obstacles):
            if _collide(boxes[ee], obj):
                found.append(LinkCollision(ee, "obstacle", o))
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if _collide(boxes[a], boxes[b]):
                found.append(LinkCollision(a, "link", b))
    return found


def _check_collisions(stances: list[dict[str, _PlanContact]], env: Environment, robot: RobotModel,
                      report: ValidationReport) -> None:
    scene = collision_scene(env)
    for i, parsed in enumerate(stances):
        contacts = {ee: pc.contact for ee, pc in parsed.items()
                    if 0 <= pc.contact.surface < len(env.surfaces)}
        if not contacts:
            continue
        report.count("collision", len(contacts))
        for hit in link_collisions(Stance(contacts), env, robot, scene=scene):
            report.add("collision", hit.describe(), stance=i, end_effector=hit.end_effector)


__all__ = ["PLAN_FORMAT", "LinkCollision", "ValidationReport", "Violation", "check_plan_structure",
           "collision_scene", "link_collisions", "load_plan_document", "validate_plan"]
