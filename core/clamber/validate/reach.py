"""Reach: every stance within the robot's loose kinematic bounds (Ch. III §3.3, ``robot.reach``).

Recomputed from the plan's contacts and the robot's numbers
(``conf/robot/<name>.yaml``: ``reach``, ``torso_height``, ``shoulders``), not
through the planner's checker:

* feet: the XY distance between the foot centres lies in
  ``[foot_distance_min, foot_distance_max]``; their height difference is at
  most ``step_height_max``; the left foot is on the left of the right one (its
  offset along the right foot's lateral axis is at least ``foot_distance_min / 2``:
  the legs do not cross);
* palms: the distance from the shoulder point to the palm lies in
  ``palm_distance``. The shoulder point is the robot's ``shoulders`` offset in
  the approximate torso frame of Eq. 3.1: at the feet mid-point raised by
  ``torso_height``, turned by the mean heading of the feet.

The first stance is the environment's start (check ``start``) and is not
checked here. Check ``reach``.
"""
from __future__ import annotations

import math

import numpy as np

from clamber.model.geometry import FloatArray
from clamber.model.robot import RobotModel
from clamber.model.types import FEET, LEFT_FOOT, RIGHT_FOOT
from clamber.validate.report import ValidationReport
from clamber.validate.structure import PlanStance

REACH_TOLERANCE = 1e-6
"""Slack (m) on every bound, for rounding in the plan file."""


def _heading(rotation: FloatArray) -> float:
    """Yaw (rad) of a foot frame: its x axis projected on the XY plane."""
    return math.atan2(float(rotation[1, 0]), float(rotation[0, 0]))


def reach_problems(stance: PlanStance, robot: RobotModel) -> list[tuple[str | None, str]]:
    """``(end effector, what)`` for each reach bound the stance breaks; [] when it is within reach."""
    reach = robot.reach
    left, right = stance[LEFT_FOOT].contact, stance[RIGHT_FOOT].contact
    problems: list[tuple[str | None, str]] = []
    delta = left.position - right.position
    planar = math.hypot(float(delta[0]), float(delta[1]))
    if planar < reach.foot_distance_min - REACH_TOLERANCE:
        problems.append((None, f"the feet are {planar:.3f} m apart (robot.reach.foot_distance_min "
                               f"= {reach.foot_distance_min:g} m)"))
    if planar > reach.foot_distance_max + REACH_TOLERANCE:
        problems.append((None, f"the feet are {planar:.3f} m apart (robot.reach.foot_distance_max "
                               f"= {reach.foot_distance_max:g} m)"))
    rise = abs(float(delta[2]))
    if rise > reach.step_height_max + REACH_TOLERANCE:
        problems.append((None, f"the feet are {rise:.3f} m apart in height (robot.reach.step_height_max "
                               f"= {reach.step_height_max:g} m)"))
    yaw = _heading(right.rotation)
    lateral = -math.sin(yaw) * float(delta[0]) + math.cos(yaw) * float(delta[1])
    if lateral < 0.5 * reach.foot_distance_min - REACH_TOLERANCE:
        problems.append((LEFT_FOOT, f"the left foot is {lateral:.3f} m to the left of the right foot "
                                    f"(at least foot_distance_min / 2 = {0.5 * reach.foot_distance_min:g} m: "
                                    f"the legs would cross)"))
    hands = [ee for ee in stance if ee not in FEET]
    if hands:
        a, b = _heading(left.rotation), _heading(right.rotation)
        heading = math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))
        c, s = math.cos(heading), math.sin(heading)
        turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        torso = 0.5 * (left.position + right.position) + np.array([0.0, 0.0, robot.torso_height])
        low, high = reach.palm_distance
        for hand in hands:
            shoulder = torso + turn @ np.asarray(robot.shoulders[hand], dtype=float)
            distance = float(np.linalg.norm(stance[hand].contact.position - shoulder))
            if not low - REACH_TOLERANCE <= distance <= high + REACH_TOLERANCE:
                problems.append((hand, f"the palm is {distance:.3f} m from its shoulder point "
                                       f"(robot.reach.palm_distance = [{low:g}, {high:g}] m)"))
    return problems


def check_reach(stances: list[PlanStance], robot: RobotModel, report: ValidationReport) -> None:
    """``reach`` for stances 1, 2, …: one violation per broken bound, naming the stance (and end effector)."""
    for i, stance in enumerate(stances[1:], start=1):
        if not all(f in stance for f in FEET):
            continue                                     # a structure violation already
        report.count("reach")
        for ee, what in reach_problems(stance, robot):
            report.add("reach", what, stance=i, end_effector=ee)


__all__ = ["REACH_TOLERANCE", "check_reach", "reach_problems"]
