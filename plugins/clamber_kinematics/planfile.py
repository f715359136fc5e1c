"""Reading plan files (SPEC §2) for the motion and view commands, and filling their motion blocks."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from clamber.errors import InputError
from clamber.model.robot import RobotModel, load_robot, robot_from_mapping
from clamber.model.types import END_EFFECTORS, Action, ActionType, Contact, Environment, Stance


@dataclass
class PlanData:
    """A plan's environment, robot, stances and actions."""

    document: dict[str, Any]
    environment: Environment
    robot: RobotModel
    stances: list[Stance]
    actions: list[Action]


def plan_robot(document: Mapping[str, Any], source: str) -> RobotModel:
    """The plan's robot: its config's ``robot`` block if it names the same robot, else the builtin one."""
    name = document["robot"]["name"]
    config = document.get("config") or {}
    block = config.get("robot") if isinstance(config, Mapping) else None
    if isinstance(block, Mapping) and block.get("name") == name:
        return robot_from_mapping(block, f"{source}: config.robot")
    try:
        return load_robot(str(name))
    except InputError as exc:
        raise InputError(f"robot.name: {exc}", source) from None


def read_plan(path: str) -> PlanData:
    """Load and interpret a plan file; every problem is a one-line :class:`InputError`."""
    from clamber.formats.environment import environment_from_document
    from clamber.validate import load_plan_document

    document = load_plan_document(path)
    env_doc = document["environment"]
    if "document" not in env_doc:
        raise InputError("environment.document is missing (the plan embeds no environment)", path)
    environment = environment_from_document(env_doc["document"], source=f"{path}: environment.document",
                                            sha256=env_doc.get("sha256"))
    robot = plan_robot(document, path)
    stances, actions = plan_sequence(document, environment, path)
    return PlanData(document, environment, robot, stances, actions)


def plan_sequence(document: Mapping[str, Any], environment: Environment,
                  source: str = "plan") -> tuple[list[Stance], list[Action]]:
    """Stances and actions of a plan document, checked for consistency."""
    stances = []
    n_surfaces = len(environment.surfaces)
    for i, raw in enumerate(document.get("stances", [])):
        contacts = {}
        for ee, entry in raw["contacts"].items():
            if ee not in END_EFFECTORS:
                raise InputError(f"stances[{i}]: unknown end effector {ee!r}", source)
            surface = int(entry["surface"])
            if not 0 <= surface < n_surfaces:
                raise InputError(f"stances[{i}].contacts.{ee}.surface {surface} is not a surface index "
                                 f"(0..{n_surfaces - 1})", source)
            contacts[ee] = Contact.from_quaternion(ee, entry["position"], entry["quaternion"], surface)
        stances.append(Stance(contacts))
    raw_transitions = document.get("transitions", [])
    if stances and len(raw_transitions) != len(stances) - 1:
        raise InputError(f"{len(raw_transitions)} transitions for {len(stances)} stances", source)
    actions = []
    for k, raw in enumerate(raw_transitions):
        ee, kind = raw["end_effector"], raw["type"]
        if ee not in END_EFFECTORS:
            raise InputError(f"transitions[{k}].end_effector {ee!r} is unknown", source)
        try:
            action_type = ActionType(kind)
        except ValueError:
            raise InputError(f"transitions[{k}].type {kind!r} is not move, add or break", source) from None
        before, after = stances[k], stances[k + 1]
        if action_type is ActionType.BREAK and (ee not in before or ee in after):
            raise InputError(f"transitions[{k}]: break of {ee} does not match the stances", source)
        if action_type is ActionType.ADD and (ee in before or ee not in after):
            raise InputError(f"transitions[{k}]: add of {ee} does not match the stances", source)
        if action_type is ActionType.MOVE and (ee not in before or ee not in after):
            raise InputError(f"transitions[{k}]: move of {ee} does not match the stances", source)
        actions.append(Action(ee, action_type))
    return stances, actions


__all__ = ["PlanData", "plan_robot", "plan_sequence", "read_plan"]
