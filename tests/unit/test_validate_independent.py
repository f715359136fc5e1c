"""The validator does not share the planner's balance code: a bug seeded there does not pass ``clamber validate``."""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import yaml

import clamber.physics.statics as statics
from clamber.app.cli import compose, run_plan
from clamber.formats.plan_reader import load_plan_document
from clamber.validate import validate_plan

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples" / "formats"
SLOPE = math.radians(30.0)   # tan 30° = 0.577 > μ = 0.5: a foot on it cannot carry any weight


def slippery_slope(path: Path) -> Path:
    """Flat start (x ≤ 0.5), then a 30° slope down, μ = 0.5; the goal lies on the slope.

    Reaching it needs both feet on the slope at once, and a support of one foot
    on the slope admits no static equilibrium: the real planner finds no plan.
    """
    x1, z1 = 0.5 + 1.4 * math.cos(SLOPE), -1.4 * math.sin(SLOPE)
    gx = 0.5 + 0.9 * math.cos(SLOPE)
    document = {
        "format": "clamber.environment/1", "name": "slippery_slope", "friction": 0.5,
        "surfaces": [{"kind": "ground", "vertices": [[-0.5, -1, 0], [0.5, -1, 0], [0.5, 1, 0], [-0.5, 1, 0]]},
                     {"kind": "ground", "vertices": [[0.5, -1, 0], [x1, -1, z1], [x1, 1, z1], [0.5, 1, 0]]}],
        "start": {"left_foot": {"position": [0.2, 0.1, 0], "quaternion": [0, 0, 0, 1]},
                  "right_foot": {"position": [0.2, -0.1, 0], "quaternion": [0, 0, 0, 1]}},
        "goal": {"position": [gx, 0.0, -(gx - 0.5) * math.tan(SLOPE)], "radius": 0.25},
    }
    path.write_text(yaml.safe_dump(document))
    return path


def plan(scene: Path, out: Path, max_expansions: int) -> dict:
    """Greedy best-first (weighted A*) so the first plan ends the search."""
    cfg, registry = compose([f"env={scene}", f"out={out}", "plot=null", "time_limit=20", "progress=false",
                             "search=weighted_astar", f"max_expansions={max_expansions}"])
    return run_plan(cfg, registry, quiet=True)[1]


def accept_everything(patches, mass=1.0, **_):
    """The seeded bug: every support balances any CoM within 10 m."""
    return np.array([[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]])


def test_seeded_balance_bug_is_caught(tmp_path, monkeypatch):
    scene = slippery_slope(tmp_path / "slope.yaml")
    honest = plan(scene, tmp_path / "honest.json", 150)
    assert honest["status"] == "no_plan"
    assert honest["stats"]["rejections"].get("balance", 0) > 0

    monkeypatch.setattr(statics, "static_equilibrium_polygon", accept_everything)
    buggy = plan(scene, tmp_path / "buggy.json", 3000)
    assert buggy["status"] == "success"
    report = validate_plan(load_plan_document(tmp_path / "buggy.json"))
    assert report.failed_checks == {"balance"}, report.summary()
    assert report.violations
    for v in report.violations:
        # each names a stance and a one-foot support, and that foot stands on the slope there
        (ee,) = v.message.split("on the support {")[1].rstrip("}").split(", ")
        assert buggy["stances"][v.stance]["contacts"][ee]["position"][0] > 0.5, str(v)


def example_plan() -> dict:
    return copy.deepcopy(load_plan_document(EXAMPLES / "walk_flat.plan.json"))


def test_crossed_legs_break_reach():
    """The left foot steps to the right of the right foot (lateral -0.1 m < foot_distance_min / 2 = 0.075 m):
    balanced, collision free, on the ground, but out of reach."""
    plan = example_plan()
    plan["stances"] = [plan["stances"][0],
                       {"contacts": {"left_foot": {"position": [0.3, -0.2, 0], "quaternion": [0, 0, 0, 1],
                                                   "surface": 0},
                                     "right_foot": plan["stances"][0]["contacts"]["right_foot"]}}]
    plan["transitions"] = [{"end_effector": "left_foot", "type": "move", "cost": {"total": 1.0}}]
    plan["status"] = "no_plan"
    report = validate_plan(plan)
    assert report.failed_checks == {"reach"}, report.summary()
    (v,) = report.violations
    assert (v.stance, v.end_effector) == (1, "left_foot") and "legs would cross" in v.message


def test_palm_beyond_arm_length_breaks_reach():
    """palm_on_wall's palm slid 0.8 m along its wall: at stance 3 it is 1.3 m from the shoulder point
    (palm_distance[1] = 0.79 m)."""
    plan = copy.deepcopy(load_plan_document(EXAMPLES / "palm_on_wall.plan.json"))
    placed = next(i for i, s in enumerate(plan["stances"]) if "left_hand" in s["contacts"]
                  or "right_hand" in s["contacts"])
    hand = next(ee for ee in plan["stances"][placed]["contacts"] if ee.endswith("hand"))
    for stance in plan["stances"][placed:]:
        if hand in stance["contacts"]:
            stance["contacts"][hand]["position"][0] += 0.8
    report = validate_plan(plan)
    reach = [v for v in report.violations if v.check == "reach"]
    assert reach and all(v.end_effector == hand and "palm_distance" in v.message for v in reach)
    assert reach[0].stance == placed


def test_recorded_com_is_checked_at_touch_down():
    """walk_flat with the CoM each stance records when it is reached: over the foot that stayed down it
    balances; over the foot just placed (not yet carrying weight) it does not, though the torso-point disc
    alone would have found a CoM."""
    plan = example_plan()
    plan["stances"][1]["com"] = [0.0, -0.08, 0.9]      # over the right foot: transition 0's support
    plan["stances"][2]["com"] = [0.2, 0.08, 0.9]       # over the left foot: transition 1's support
    report = validate_plan(plan)
    assert report.ok, report.summary()
    plan["stances"][1]["com"] = [0.2, 0.1, 0.9]        # over the left foot that just touched down
    report = validate_plan(plan)
    (v,) = report.violations
    assert (v.check, v.stance, v.transition) == ("balance", 1, 0)
    assert v.message == ("at touch-down, the CoM [0.2, 0.1, 0.9] the stance records is not in static "
                         "equilibrium on the support {right_foot}")
