#!/usr/bin/env python
"""Measure the Talos robot description (``conf/robot/talos.yaml``) from its URDF.

Loads ``talos_reduced.urdf`` from the PyPI package ``example-robot-data`` with
pinocchio, puts the robot in the SRDF ``half_sitting`` posture and derives every
number of the robot description; prints it as YAML (``--write PATH`` also writes
it). The reach bounds that need whole-body kinematics (``step_height_max``,
``com_offset_max``) and the check of ``foot_distance_max`` use placo IK; with
``--no-ik`` the script prints the provisional values of the current YAML for
those two instead. Runs in ~10 s.

Frames and conventions
----------------------
* Foot contact frame: ``left_sole_link`` / ``right_sole_link`` (z up, x to the toes).
* Palm contact: the Talos hand is a 3-finger gripper with no flat palm; the
  flattest thing it can press on a surface is the end face of its (fixed,
  straight) fingers. The contact frame is ``gripper_<side>_base_link`` (its z
  axis points back up the forearm, i.e. out of a surface the fingers press on,
  matching the contact-frame convention) and the footprint centre lies at
  ``frame_offset`` in that frame (the centre of the fingertip end face).
* Torso frame of Eq. 3.1: origin = feet midpoint + [0, 0, torso_height], yaw =
  mean foot yaw. The shoulder point is the centre of the shoulder "ball": the
  point where the axes of ``arm_<side>_2_joint`` (x) and ``arm_<side>_3_joint``
  (z) intersect (joints 1 and 2 do not intersect: joint 2 sits 0.137 m outboard
  of the vertical axis of joint 1).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

URDF_REL = "example-robot-data/robots/talos_data/robots/talos_reduced.urdf"
SRDF_REL = "example-robot-data/robots/talos_data/srdf/talos.srdf"
POSTURE = "half_sitting"
SIDES = {"left": 1.0, "right": -1.0}
FOOT_FRAME = "{side}_sole_link"
FOOT_JOINT = "leg_{side}_6_joint"          # the joint that carries the foot's rigid body
HAND_FRAME = "gripper_{side}_base_link"
HAND_JOINT = "arm_{side}_7_joint"          # the last wrist joint: hand = its subtree
FINGER_BODIES = ("inner_double", "inner_single", "fingertip_1", "fingertip_2", "fingertip_3")
FACE_TOLERANCE = 0.001                      # vertices within 1 mm of the lowest: the face that touches a plane
FOOT_MARGIN = 0.02                          # gap between the two feet at foot_distance_min
IK_TOLERANCE = 0.002                        # IK target reached when every error < 2 mm


@dataclass
class Talos:
    """Pinocchio model, data and collision geometry, posed in half-sitting."""

    model: Any
    data: Any
    geom: Any
    gdata: Any
    q: np.ndarray
    urdf: Path


def load(urdf_rel: str = URDF_REL, srdf_rel: str = SRDF_REL) -> Talos:
    """Load the URDF (free-flyer root) and its collision geometry; pose it in half-sitting."""
    import pinocchio as pin

    from clamber.model.robot import ros_share_directory

    share = ros_share_directory()
    urdf = share / urdf_rel
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=[str(share)])
    pin.loadReferenceConfigurations(model, str(share / srdf_rel), False)
    q = np.array(model.referenceConfigurations[POSTURE], dtype=float)
    data, gdata = model.createData(), geom.createData()
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    pin.centerOfMass(model, data, q)
    return Talos(model, data, geom, gdata, q, urdf)


def frame_pose(t: Talos, name: str) -> Any:
    """World placement (``pin.SE3``) of a frame in half-sitting."""
    if not t.model.existFrame(name):
        raise KeyError(f"frame {name!r} not in the model")
    return t.data.oMf[t.model.getFrameId(name)]


def joint_position(t: Talos, name: str) -> np.ndarray:
    return np.array(t.data.oMi[t.model.getJointId(name)].translation)


# --------------------------------------------------------------------------- mass, heights, torso

def mass(t: Talos) -> float:
    import pinocchio as pin

    return float(pin.computeTotalMass(t.model))


def sole_height(t: Talos) -> float:
    """Mean height of the two sole frames in half-sitting (≈ 0)."""
    return float(np.mean([frame_pose(t, FOOT_FRAME.format(side=s)).translation[2] for s in SIDES]))


def torso_height(t: Talos) -> float:
    """``z_offset`` of Eq. 3.1: base_link (free-flyer) height above the soles."""
    return float(frame_pose(t, "base_link").translation[2] - sole_height(t))


def com_height(t: Talos) -> float:
    return float(t.data.com[0][2] - sole_height(t))


def torso_frame(t: Talos) -> tuple[np.ndarray, np.ndarray]:
    """Origin and rotation of the Eq. 3.1 torso frame in half-sitting."""
    import pinocchio as pin

    feet = [frame_pose(t, FOOT_FRAME.format(side=s)) for s in SIDES]
    mid = np.mean([f.translation for f in feet], axis=0)
    yaw = float(np.mean([pin.rpy.matrixToRpy(f.rotation)[2] for f in feet]))
    c, s = math.cos(yaw), math.sin(yaw)
    origin = mid + np.array([0.0, 0.0, torso_height(t)])
    return origin, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def shoulder_world(t: Talos, side: str) -> np.ndarray:
    """Shoulder ball centre: arm_2/arm_3 joint origin (their axes intersect there)."""
    p2, p3 = joint_position(t, f"arm_{side}_2_joint"), joint_position(t, f"arm_{side}_3_joint")
    assert np.allclose(p2, p3), "arm joints 2 and 3 no longer coincide"
    return p2


def shoulder(t: Talos, side: str) -> np.ndarray:
    """Shoulder point in the Eq. 3.1 torso frame."""
    origin, rot = torso_frame(t)
    return rot.T @ (shoulder_world(t, side) - origin)


def com_offset_half_sitting(t: Talos) -> float:
    origin, _ = torso_frame(t)
    return float(np.linalg.norm(t.data.com[0][:2] - origin[:2]))


# --------------------------------------------------------------------------- geometry

def _local_vertices(geometry: Any) -> np.ndarray:
    """Vertices (meshes) or a surface sampling (primitives) of a coal geometry, in its own frame."""
    kind = type(geometry).__name__
    if hasattr(geometry, "vertices"):
        return np.asarray(geometry.vertices(), dtype=float)
    if kind == "Cylinder":
        a = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        r, h = geometry.radius, geometry.halfLength
        return np.vstack([np.c_[r * np.cos(a), r * np.sin(a), np.full_like(a, z)] for z in (-h, h)])
    if kind == "Box":
        h = np.asarray(geometry.halfSide)
        return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    raise TypeError(f"no vertices for {kind}")


def subtree_geometry(t: Talos, joint: str) -> list[int]:
    """Collision geometry ids attached to ``joint`` or any joint below it."""
    jid = t.model.getJointId(joint)
    subtree = set(t.model.subtrees[jid])
    return [i for i, g in enumerate(t.geom.geometryObjects) if g.parentJoint in subtree]


def vertices_in_frame(t: Talos, geometry_ids: list[int], frame: str) -> np.ndarray:
    """All vertices of the given collision geometry, in ``frame`` coordinates."""
    pose = frame_pose(t, frame)
    points = []
    for i in geometry_ids:
        placement = t.gdata.oMg[i]
        world = _local_vertices(t.geom.geometryObjects[i].geometry) @ placement.rotation.T + placement.translation
        points.append((world - pose.translation) @ pose.rotation)
    return np.vstack(points)


def contact_face(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(min xy, max xy, z) of the vertices within FACE_TOLERANCE of the lowest one (the flat contact face)."""
    z0 = points[:, 2].min()
    face = points[points[:, 2] <= z0 + FACE_TOLERANCE]
    return face[:, :2].min(0), face[:, :2].max(0), float(z0)


def centred_box(points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """[lx, ly, lz] of the box centred (in xy) on ``centre`` and standing on its z that encloses ``points``."""
    rel = points - centre
    return np.array([2 * np.abs(rel[:, 0]).max(), 2 * np.abs(rel[:, 1]).max(), rel[:, 2].max()])


def foot(t: Talos, side: str = "left") -> dict[str, Any]:
    """Footprint of the sole (collision geometry of leg_*_6_link) in the sole frame."""
    frame = FOOT_FRAME.format(side=side)
    points = vertices_in_frame(t, subtree_geometry(t, FOOT_JOINT.format(side=side)), frame)
    lo, hi, z0 = contact_face(points)
    return {"frame": frame, "size": hi - lo, "centre": np.r_[(lo + hi) / 2, z0],
            "outline": points[:, :2].max(0) - points[:, :2].min(0),
            "link_box": centred_box(points, np.zeros(3))}


def hand(t: Talos, side: str = "left") -> dict[str, Any]:
    """Palm footprint: the fingertip end face, in the gripper base frame; link box = the hand's rigid body."""
    frame = HAND_FRAME.format(side=side)
    finger_ids = [t.geom.getGeometryId(f"gripper_{side}_{b}_link_0") for b in FINGER_BODIES]
    lo, hi, z0 = contact_face(vertices_in_frame(t, finger_ids, frame))
    centre = np.r_[(lo + hi) / 2, z0]
    body = vertices_in_frame(t, subtree_geometry(t, HAND_JOINT.format(side=side)), frame)
    return {"frame": frame, "size": hi - lo, "offset": centre, "link_box": centred_box(body, centre)}


# --------------------------------------------------------------------------- reach (closed form)

def leg_dimensions(t: Talos) -> dict[str, float]:
    """Hip width, hip and ankle heights above the soles, thigh/shank lengths (half-sitting)."""
    lh, rh = joint_position(t, "leg_left_1_joint"), joint_position(t, "leg_right_1_joint")
    ankle = joint_position(t, "leg_left_5_joint")
    knee = joint_position(t, "leg_left_4_joint")
    for a, b in (("leg_left_1_joint", "leg_left_3_joint"), ("leg_left_5_joint", "leg_left_6_joint")):
        assert np.allclose(joint_position(t, a), joint_position(t, b)), f"{a} and {b} no longer coincide"
    thigh, shank = float(np.linalg.norm(knee - lh)), float(np.linalg.norm(ankle - knee))
    return {"hip_width": float(np.linalg.norm(lh[:2] - rh[:2])), "hip_height": float(lh[2] - sole_height(t)),
            "ankle_height": float(ankle[2] - sole_height(t)), "thigh": thigh, "shank": shank,
            "leg": thigh + shank}


def foot_distance_max(t: Talos) -> float:
    """Widest foot-centre separation with the pelvis at its half-sitting height.

    Each ankle (straight above its sole centre, foot flat) must lie within the
    straight-leg length L of its hip. With the hips at height z_h (half-sitting,
    the lowest pelvis height of the standing range half-sitting -> straight legs;
    higher pelvis -> smaller reach) and the ankles at z_a above the soles, an
    ankle reaches r = sqrt(L^2 - (z_h - z_a)^2) horizontally from its hip, and
    the widest separation (legs splayed apart, along the hip axis) is
    D = w_hip + 2 r. Hip-roll (±30°) and ankle-roll (±30°) limits allow this
    (the legs tilt ~25°). Along x (one foot ahead) it is sqrt(w_hip^2 + 4 r^2).
    """
    d = leg_dimensions(t)
    r = math.sqrt(max(d["leg"] ** 2 - (d["hip_height"] - d["ankle_height"]) ** 2, 0.0))
    return d["hip_width"] + 2.0 * r


def foot_distance_forward(t: Talos) -> float:
    d = leg_dimensions(t)
    r = math.sqrt(max(d["leg"] ** 2 - (d["hip_height"] - d["ankle_height"]) ** 2, 0.0))
    return math.hypot(d["hip_width"], 2.0 * r)


def palm_distance(t: Talos, side: str = "left") -> tuple[float, float]:
    """(min, max) distance from the shoulder point to the palm footprint centre.

    max: arm fully stretched (arm joints 2..7 at 0; the elbow's upper limit is
    0 = straight) - the manipulator length shoulder->elbow->wrist->fingertips.
    min: elbow bent to its limit (arm_4 lower limit, -135°) with a straight
    wrist - the closest the palm comes without folding the wrist back (which
    the planner's palm, facing away from the shoulder, cannot use anyway).
    """
    import pinocchio as pin

    m = t.model
    shoulder_pt = shoulder_world(t, side)
    offset = hand(t, side)["offset"]

    def distance(arm_4: float) -> float:
        q = t.q.copy()
        for k in range(2, 8):
            q[m.joints[m.getJointId(f"arm_{side}_{k}_joint")].idx_q] = 0.0
        q[m.joints[m.getJointId(f"arm_{side}_4_joint")].idx_q] = arm_4
        data = m.createData()
        pin.framesForwardKinematics(m, data, q)
        palm = data.oMf[m.getFrameId(HAND_FRAME.format(side=side))].act(offset)
        # the shoulder ball does not move with joints 2..7 (arm_1 is left at half-sitting)
        return float(np.linalg.norm(palm - shoulder_pt))

    j4 = m.getJointId(f"arm_{side}_4_joint")
    lower = float(m.lowerPositionLimit[m.joints[j4].idx_q])
    upper = float(m.upperPositionLimit[m.joints[j4].idx_q])
    straight = 0.0 if lower <= 0.0 <= upper else (upper if abs(upper) < abs(lower) else lower)
    bent = lower if abs(lower) > abs(upper) else upper
    return distance(bent), distance(straight)


# --------------------------------------------------------------------------- reach (whole-body IK)

class IK:
    """placo whole-body IK from half-sitting: feet frame tasks, upright pelvis, optional CoM XY."""

    def __init__(self, t: Talos) -> None:
        import placo

        self.placo, self.t = placo, t
        self.robot = placo.RobotWrapper(str(t.urdf))       # with collision geometry, for self-collisions
        assert list(self.robot.model.names) == list(t.model.names)
        m = t.model
        self.posture = {n: float(t.q[m.joints[m.getJointId(n)].idx_q]) for n in self.robot.joint_names()}
        self._reset()
        # pairs touching in half-sitting (adjacent links, conservative meshes) are not counted
        self.allowed = self._collisions()

    def _reset(self) -> None:
        self.robot.state.q = self.t.q.copy()
        self.robot.update_kinematics()

    def _collisions(self) -> set[tuple[str, str]]:
        return {(c.bodyA, c.bodyB) for c in self.robot.self_collisions(False)}

    def solve(self, feet: dict[str, np.ndarray], com_xy: np.ndarray | None = None,
              base_z: float | None = None, iterations: int = 300) -> tuple[float, bool]:
        """Largest remaining task error (m) and whether the result has a new self-collision."""
        placo = self.placo
        self._reset()
        solver = placo.KinematicsSolver(self.robot)
        solver.enable_joint_limits(True)
        solver.add_regularization_task(1e-6)
        for side, position in feet.items():
            target = np.eye(4)
            target[:3, 3] = position
            solver.add_frame_task(FOOT_FRAME.format(side=side), target).configure(side, "soft", 1.0, 1.0)
        solver.add_orientation_task("base_link", np.eye(3)).configure("pelvis", "soft", 1.0)
        posture = solver.add_joints_task()
        posture.set_joints({n: v for n, v in self.posture.items() if not n.startswith("leg_")})
        posture.configure("posture", "soft", 1e-2)
        if com_xy is not None:
            com = solver.add_com_task(np.array([com_xy[0], com_xy[1], 0.0]))
            com.mask.set_axises("xy")
            com.configure("com", "soft", 1.0)
        if base_z is not None:
            height = solver.add_position_task("base_link", np.array([0.0, 0.0, base_z]))
            height.mask.set_axises("z")
            height.configure("height", "soft", 1.0)
        for _ in range(iterations):
            solver.solve(True)
            self.robot.update_kinematics()
        errors = [np.linalg.norm(self.robot.get_T_world_frame(FOOT_FRAME.format(side=s))[:3, 3] - p)
                  for s, p in feet.items()]
        if com_xy is not None:
            errors.append(np.linalg.norm(self.robot.com_world()[:2] - com_xy))
        if base_z is not None:
            errors.append(abs(self.robot.get_T_world_frame("base_link")[2, 3] - base_z))
        return float(max(errors)), bool(self._collisions() - self.allowed)

    def feasible(self, *args: Any, **kwargs: Any) -> bool:
        error, collides = self.solve(*args, **kwargs)
        return error < IK_TOLERANCE and not collides


def _bisect(ok: Any, lo: float, hi: float, steps: int = 7) -> float:
    """Largest value in [lo, hi] with ok(value), assuming ok is monotone (ok(lo) is True)."""
    if ok(hi):
        return hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def nominal_feet(t: Talos) -> dict[str, np.ndarray]:
    return {s: np.array(frame_pose(t, FOOT_FRAME.format(side=s)).translation) for s in SIDES}


def step_height_max(t: Talos, ik: IK) -> tuple[float, dict[float, float]]:
    """Largest rise of one foot over the other holdable in both critical configurations.

    Right foot at its half-sitting pose, left foot raised by h (and x ahead, for
    x in 0, 0.15, 0.30 m; feet a hip width apart); a step needs the CoM above
    the high foot (to lift the low one) and above the low foot (to lift the high
    one), both feet flat, pelvis upright, within joint limits and without new
    self-collisions. Bisection on h; the bound is the largest over x.
    """
    feet = nominal_feet(t)
    found = {}
    for ahead in (0.0, 0.15, 0.30):
        def ok(h: float) -> bool:
            high = feet["left"] + np.array([ahead, 0.0, h])
            targets = {"left": high, "right": feet["right"]}
            return all(ik.feasible(targets, com_xy=c[:2]) for c in (high, feet["right"]))
        found[ahead] = _bisect(ok, 0.0, 0.8)
    return max(found.values()), found


def com_offset_max(t: Talos, ik: IK) -> tuple[float, dict[str, float]]:
    """Largest horizontal CoM offset from the Eq. 3.1 torso point that a quasi-static step can need.

    The balance check binds when the support is one foot far from the feet
    midpoint: lifting the other foot needs the CoM above the support foot. So:
    right foot at its half-sitting pose, left foot moved by s along a direction
    (sideways, ahead, diagonal), CoM XY task at the centre of one foot (either),
    both feet flat, pelvis upright (soft), arms and torso free, joint limits, no
    new self-collisions; bisection on s for the widest separation d; the offset
    is then d / 2 (CoM at the foot centre: a loose bound, the support polygon's
    near edge is closer). The bound is the largest over the directions.
    """
    feet = nominal_feet(t)
    found = {}
    for name, direction in (("sideways", (0.0, 1.0)), ("ahead", (1.0, 0.0)), ("diagonal", (0.7071, 0.7071))):
        move = np.array([direction[0], direction[1], 0.0])
        for over in SIDES:
            def ok(step: float) -> bool:
                targets = {"left": feet["left"] + step * move, "right": feet["right"]}
                return ik.feasible(targets, com_xy=targets[over][:2])
            step = _bisect(ok, 0.0, 0.8)
            separation = float(np.linalg.norm((feet["left"] + step * move - feet["right"])[:2]))
            found[f"{name}/{over}"] = separation / 2.0
    return max(found.values()), found


def com_lean_max(t: Talos, ik: IK) -> dict[int, float]:
    """For information: CoM XY offset IK can hold with the feet in half-sitting, per azimuth (deg)."""
    origin, rot = torso_frame(t)
    feet = nominal_feet(t)
    found = {}
    for deg in range(0, 360, 90):
        a = math.radians(deg)
        direction = rot[:2, :2] @ np.array([math.cos(a), math.sin(a)])
        found[deg] = _bisect(lambda r: ik.feasible(feet, com_xy=origin[:2] + r * direction), 0.0, 0.6)
    return found


def check_foot_distance(t: Talos, ik: IK, distance: float) -> dict[str, bool]:
    """IK check of the closed form: feet ``f * distance`` apart laterally, pelvis held at half-sitting height."""
    feet = nominal_feet(t)
    mid = 0.5 * (feet["left"] + feet["right"])
    base_z = float(frame_pose(t, "base_link").translation[2])
    out = {}
    for f in (0.98, 1.2):
        targets = {s: mid + np.array([0.0, sign * f * distance / 2.0, 0.0]) for s, sign in SIDES.items()}
        out[f"{f:g}x"] = ik.feasible(targets, base_z=base_z)
    return out


# --------------------------------------------------------------------------- all together

def _up(value: float, step: float = 0.01) -> float:
    return round(math.ceil(value / step - 1e-9) * step, 3)


def _down(value: float, step: float = 0.01) -> float:
    return round(math.floor(value / step + 1e-9) * step, 3)


def _cm(value: float) -> float:
    """Nearest cm, halves up (0.095 -> 0.10)."""
    return round(math.floor(value * 100.0 + 0.5 + 1e-6) / 100.0, 2)


def measure(t: Talos | None = None, ik: bool = True) -> dict[str, Any]:
    """Every number of the robot description, raw (unrounded) and with notes."""
    t = t or load()
    out: dict[str, Any] = {
        "mass": mass(t), "torso_height": torso_height(t), "com_height": com_height(t),
        "shoulders": {f"{s}_hand": shoulder(t, s) for s in SIDES},
        "feet": {s: foot(t, s) for s in SIDES}, "hands": {s: hand(t, s) for s in SIDES},
        "legs": leg_dimensions(t), "foot_distance_max": foot_distance_max(t),
        "foot_distance_forward": foot_distance_forward(t),
        "palm_distance": palm_distance(t, "left"), "palm_distance_right": palm_distance(t, "right"),
        "com_offset_half_sitting": com_offset_half_sitting(t),
    }
    out["foot_distance_min"] = float(out["feet"]["left"]["outline"][1]) + FOOT_MARGIN
    if ik:
        solver = IK(t)
        out["step_height_max"], out["step_height_by_x"] = step_height_max(t, solver)
        out["com_offset_max"], out["com_offset_by_direction"] = com_offset_max(t, solver)
        out["com_lean"] = com_lean_max(t, solver)
        out["foot_distance_check"] = check_foot_distance(t, solver, _up(out["foot_distance_max"]))
    return out


def _kept(key: str) -> float:
    """A reach value of the current conf/robot/talos.yaml (for --no-ik)."""
    from clamber.model.robot import load_robot

    return float(getattr(load_robot("talos").reach, key))


def to_yaml(r: dict[str, Any]) -> str:
    """The robot description, in the format of ``conf/robot/talos.yaml``, with a comment per number."""
    def vec(v: Any, nd: int = 3) -> str:
        return "[" + ", ".join(f"{round(float(x), nd) + 0.0:g}" for x in v) + "]"

    lf, lh = r["feet"]["left"], r["hands"]["left"]
    legs = r["legs"]
    lines = [
        "# Talos, measured by tools/measure_robot.py from example-robot-data's talos_reduced.urdf",
        "# (pinocchio, SRDF half_sitting posture). Regenerate: python tools/measure_robot.py --write conf/robot/talos.yaml",
        "name: talos",
        f"mass: {r['mass']:.1f}  # pin.computeTotalMass of the URDF (kg)",
        f"urdf: {URDF_REL}",
        f"torso_height: {r['torso_height']:.3f}  # z_offset (Eq. 3.1): base_link height above the sole frames in half-sitting",
        f"com_height: {r['com_height']:.3f}  # CoM height above the soles in half-sitting",
        "end_effectors:",
        f"  # feet: size = xy extent of the flat sole face (collision mesh of leg_*_6_link, vertices within"
        f" {FACE_TOLERANCE * 1000:g} mm of its bottom) in the sole frame: {lf['size'][0]:.3f} x {lf['size'][1]:.3f}"
        f" (centre {vec(lf['centre'][:2])}; whole outline with the rounded rim {lf['outline'][0]:.3f} x"
        f" {lf['outline'][1]:.3f}); link_box = that mesh's bounding box centred on the sole frame",
    ]
    for s in SIDES:
        f = r["feet"][s]
        lines.append(f"  {s}_foot: {{shape: rectangle, size: {vec([_cm(v) for v in f['size']], 2)}, frame: {f['frame']},"
                     f" link_box: {vec([_up(v) for v in f['link_box']], 2)}}}")
    lines.append(
        "  # hands: Talos has a gripper, no flat palm; the palm contact is the end face of its 3 fixed fingers:"
        f" size = xy extent of the fingertip meshes' flat bottom ({FACE_TOLERANCE * 1000:g} mm) ="
        f" {lh['size'][0]:.3f} x {lh['size'][1]:.3f}; frame = gripper base (its z points back up the forearm);"
        " frame_offset = footprint centre in that frame; link_box = bounding box of the hand's rigid body"
        " (arm_*_7_link subtree: wrist, F/T sensor, gripper) centred on the footprint")
    for s in SIDES:
        h = r["hands"][s]
        lines.append(f"  {s}_hand: {{shape: rectangle, size: {vec([_cm(v) for v in h['size']], 2)}, frame: {h['frame']},"
                     f" frame_offset: {vec(h['offset'])}, link_box: {vec([_up(v) for v in h['link_box']], 2)}}}")
    pmin, pmax = r["palm_distance"]
    lines += [
        "shoulders:  # shoulder ball centre (arm_*_2/arm_*_3 joint axes intersect) in the Eq. 3.1 torso frame, half-sitting",
        f"  left_hand: {vec(r['shoulders']['left_hand'])}",
        f"  right_hand: {vec(r['shoulders']['right_hand'])}",
        "reach:",
        f"  # legs: hip width w={legs['hip_width']:.3f}, hip height z_h={legs['hip_height']:.3f}, ankle height"
        f" z_a={legs['ankle_height']:.3f}, straight leg L={legs['thigh']:.3f}+{legs['shank']:.3f}={legs['leg']:.3f}",
        f"  foot_distance_max: {_up(r['foot_distance_max']):.2f}  # w + 2*sqrt(L^2-(z_h-z_a)^2)"
        f" = {r['foot_distance_max']:.3f}: legs straight and splayed sideways, pelvis at half-sitting height"
        f" (one foot ahead: {r['foot_distance_forward']:.3f})"
        + (f"; placo IK, pelvis held: 0.98x {'ok' if r['foot_distance_check']['0.98x'] else 'FAILS'},"
           f" 1.2x {'ok' if r['foot_distance_check']['1.2x'] else 'infeasible'}" if "foot_distance_check" in r else ""),
        f"  foot_distance_min: {_down(r['foot_distance_min']):.2f}  # sole outline width {lf['outline'][1]:.3f}"
        f" + {FOOT_MARGIN} m gap: side by side the soles do not touch",
    ]
    if "step_height_max" in r:
        by_x = ", ".join(f"x={k:g}: {v:.3f}" for k, v in r["step_height_by_x"].items())
        lines.append(f"  step_height_max: {_up(r['step_height_max']):.2f}  # placo IK bisection: one foot raised"
                     f" (and x ahead), CoM over each foot in turn, joint limits, no new self-collision ({by_x})")
    else:
        lines.append(f"  step_height_max: {_kept('step_height_max')}  # NOT MEASURED (--no-ik): kept from conf/robot/talos.yaml")
    lines.append(f"  palm_distance: [{_down(pmin):.2f}, {_up(pmax):.2f}]  # shoulder point -> palm face: min ="
                 f" elbow at its -135 deg limit, straight wrist ({pmin:.3f}); max = arm fully stretched ({pmax:.3f})")
    if "com_offset_max" in r:
        by_d = ", ".join(f"{k}: {v:.3f}" for k, v in r["com_offset_by_direction"].items())
        lean = ", ".join(f"{k}: {v:.2f}" for k, v in r["com_lean"].items())
        lines.append(f"  com_offset_max: {_up(r['com_offset_max']):.2f}  # placo IK bisection: half the widest foot"
                     f" separation at which the CoM can be held above one foot, by direction/foot ({by_d});"
                     f" for information, CoM lean holdable with the feet in half-sitting, by azimuth deg: {lean}")
    else:
        lines.append(f"  com_offset_max: {_kept('com_offset_max')}  # NOT MEASURED (--no-ik): kept from conf/robot/talos.yaml")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-ik", action="store_true", help="skip the placo IK bounds (fast)")
    parser.add_argument("--write", metavar="PATH", help="also write the YAML to PATH")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    text = to_yaml(measure(ik=not args.no_ik))
    sys.stdout.write(text)
    if args.write:
        Path(args.write).write_text(text)
    print(f"# measured in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
