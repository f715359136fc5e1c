"""Hand-made environments and plan documents for the whole-body kinematics tests (and their own checks)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

from clamber.formats.environment import environment_from_document
from clamber.formats.plan import stance_document
from clamber.model.robot import load_robot
from clamber.model.types import Contact, Stance

Y = [0.0, 0.0, 0.0, 1.0]   # identity quaternion [x, y, z, w]


def environment_document(wall_x: float | None = None, wall_height: float = 0.5) -> dict[str, Any]:
    """Flat ground 4 m × 2 m; optionally a low wall across the path at ``x = wall_x`` (normal -x)."""
    surfaces: list[dict[str, Any]] = [
        {"vertices": [[-0.5, -1.0, 0.0], [3.5, -1.0, 0.0], [3.5, 1.0, 0.0], [-0.5, 1.0, 0.0]], "kind": "ground"}]
    if wall_x is not None:
        surfaces.append({"vertices": [[wall_x, 1.0, 0.0], [wall_x, -1.0, 0.0], [wall_x, -1.0, wall_height],
                                      [wall_x, 1.0, wall_height]], "kind": "wall"})
    return {"format": "clamber.environment/1", "name": "kinematics_test", "friction": 0.7,
            "surfaces": surfaces,
            "start": {"left_foot": {"position": [0.0, 0.1, 0.0], "quaternion": Y},
                      "right_foot": {"position": [0.0, -0.1, 0.0], "quaternion": Y}},
            "goal": {"position": [3.0, 0.0, 0.0], "radius": 0.3}}


def walk(steps: Sequence[tuple[str, float, float]]) -> tuple[list[Stance], list[dict[str, str]]]:
    """Stances of a walk on surface 0 from the start: each step moves ``(foot, x, y)``."""
    contacts = {"left_foot": Contact.from_quaternion("left_foot", [0.0, 0.1, 0.0], Y, 0),
                "right_foot": Contact.from_quaternion("right_foot", [0.0, -0.1, 0.0], Y, 0)}
    stances, transitions = [Stance(dict(contacts))], []
    for foot, x, y in steps:
        contacts[foot] = Contact.from_quaternion(foot, [x, y, 0.0], Y, 0)
        stances.append(Stance(dict(contacts)))
        transitions.append({"end_effector": foot, "type": "move", "cost": {"total": 1.0, "terms": {}}})
    return stances, transitions


def plan_document(env_doc: dict[str, Any], stances: Sequence[Stance], transitions: Sequence[dict[str, Any]],
                  robot_name: str = "talos") -> dict[str, Any]:
    """A SPEC §2 plan document (status success) for hand-made stances."""
    robot = load_robot("talos").to_document()
    robot["name"] = robot_name
    return {"format": "clamber.plan/1", "status": "success", "message": "", "robot": robot,
            "environment": {"name": env_doc["name"], "sha256": None, "document": env_doc},
            "balance": "quasi-static", "config": {}, "stances": [stance_document(s) for s in stances],
            "transitions": list(transitions), "solutions": [], "stats": {}}


FLAT_WALK = [("right_foot", 0.2, -0.1), ("left_foot", 0.4, 0.1), ("right_foot", 0.6, -0.1)]
#: the same walk with a 0.5 m wall at x = 0.55: transition 2 (the right foot to x = 0.75) crosses it
WALL_WALK = [("right_foot", 0.2, -0.1), ("left_foot", 0.4, 0.1), ("right_foot", 0.75, -0.1)]


def write_plan(path: Path, document: dict[str, Any]) -> Path:
    path.write_text(json.dumps(document))
    return path


def flat_plan() -> dict[str, Any]:
    env = environment_document()
    return plan_document(env, *walk(FLAT_WALK))


def wall_plan() -> dict[str, Any]:
    env = environment_document(wall_x=0.55)
    return plan_document(env, *walk(WALL_WALK))


def test_hand_made_plans_are_consistent() -> None:
    for document in (flat_plan(), wall_plan()):
        env = environment_from_document(document["environment"]["document"])
        assert len(document["stances"]) == len(document["transitions"]) + 1
        assert len(env.surfaces) >= 1
