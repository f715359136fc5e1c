"""Training transitions on randomly tilted surfaces (§6.6, Fig. 6.4 right).

Each *episode* builds a random environment — a start patch, a strip of
ground tiles either independently tilted (rubble, roll and pitch uniform in
``±max_tilt``) or following a common up/down slope, and on each side with
some probability a wall of panels at a random distance, orientation and lean
— then walks a random contact sequence through it from rest. In each visited
state a few candidate transitions (continuous random foot steps relative to
the standing foot, projected down onto the highest surface; palm contacts
ray-cast from the shoulders; palm breaks) are labelled by the optimizer, as
the original planner labelled every new branch; the walk follows one
feasible branch with the CoM state the optimizer ends it in. Categories are
drawn inversely to how often they were labelled so far, so rare palm
categories are not starved.

Three samplers (:data:`SAMPLERS`, the ``sampler=`` option of ``clamber
datagen dynamics``): ``walk``, the original ranges (about 6 % infeasible:
the decision is rarely made there); ``wide``, longer and wider steps and
every labelled branch from a perturbed CoM state (σ 8 cm, 0.6 m/s); and
``boundary``, ``wide`` with 15 % of the branches unperturbed (the CoM states
the planner feeds) and *uncertainty sampling*: for most perturbed
branches several CoM-state perturbations are proposed and the one a guide
classifier finds least certain (probability nearest 0.5) is labelled, so
the optimizer's labels fall where the feasibility decision is made.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from clamber.model.geometry import frame_from_normal_and_heading, frame_from_normal_up
from clamber.formats.environment import environment_from_document
from clamber.model.robot import RobotModel
from clamber.model.types import FEET, HANDS, LEFT_FOOT, RIGHT_FOOT, ActionType, Contact, Environment, Stance

GROUND, WALL = "ground", "wall"


@dataclass
class SamplerSettings:
    """Ranges of the random environments and transitions.

    Tilts and slopes (deg) of the ground, wall probability per side, distance
    (m), yaw and lean (deg); foot-step offsets in the standing foot's frame
    (m, deg); palm ray directions from the shoulder (deg); steps per episode
    and branches labelled per state; and the probability and size (m, m/s,
    standard deviations) of a perturbation of the initial CoM state of a
    labelled branch, which widens the CoM states seen beyond those of the
    optimizer's own trajectories (the planner queries with predicted ones).
    With ``proposals > 1``, a share ``guide_share`` of the labelled branches
    gets ``proposals`` perturbations of which the guide classifier's least
    certain one is labelled (:func:`initial_state`).
    """

    max_tilt_deg: float = 30.0
    slope_probability: float = 0.35
    max_slope_deg: float = 35.0
    wall_probability: float = 0.7
    wall_distance: tuple[float, float] = (0.45, 0.85)
    wall_yaw_deg: float = 30.0
    wall_lean_deg: float = 20.0
    tile: float = 0.5
    step_x: tuple[float, float] = (-0.3, 0.85)
    step_y: tuple[float, float] = (0.15, 0.45)
    step_yaw_deg: float = 30.0
    palm_azimuth_deg: tuple[float, float] = (-15.0, 80.0)
    palm_elevation_deg: tuple[float, float] = (-35.0, 35.0)
    episode_steps: int = 25
    branches: int = 3
    perturb_probability: float = 0.5
    perturb_com: float = 0.04
    perturb_velocity: float = 0.25
    proposals: int = 1
    guide_share: float = 0.0


_WIDE = SamplerSettings(step_x=(-0.4, 1.0), step_y=(0.12, 0.5), step_yaw_deg=40.0, perturb_probability=1.0,
                        perturb_com=0.08, perturb_velocity=0.6)
#: the named samplers of ``clamber datagen dynamics sampler=...`` (see the module docstring)
SAMPLERS = {"walk": SamplerSettings(), "wide": _WIDE,
            "boundary": replace(_WIDE, perturb_probability=0.85, proposals=8, guide_share=0.85)}

#: a guide: ``guide(category, inputs (k×dim)) -> feasibility probabilities (k,)``
Guide = Callable[[int, np.ndarray], np.ndarray]


def initial_state(rng: np.random.Generator, com: np.ndarray, velocity: np.ndarray, s: SamplerSettings,
                  encode_state: Callable[[np.ndarray, np.ndarray], tuple[int, np.ndarray]],
                  guide: Guide | None) -> tuple[np.ndarray, np.ndarray]:
    """The initial CoM position and velocity of one labelled branch.

    Unperturbed with probability ``1 - perturb_probability``; else one
    Gaussian perturbation of ``(com, velocity)`` or, for a share
    ``guide_share`` of the branches when a guide is given, the one of
    ``proposals`` perturbations whose guide probability is nearest 0.5
    (uncertainty sampling: the label is spent where the classifier's
    decision is least sure). ``encode_state(r0, v0) -> (category, inputs)``
    encodes the branch from a candidate state (Fig. 6.4).
    """
    if rng.random() >= s.perturb_probability:
        return com, velocity
    guided = guide is not None and s.proposals > 1 and rng.random() < s.guide_share
    count = s.proposals if guided else 1
    r0 = com + rng.normal(0.0, s.perturb_com, size=(count, 3))
    v0 = velocity + rng.normal(0.0, s.perturb_velocity, size=(count, 3))
    if not guided:
        return r0[0], v0[0]
    encoded = [encode_state(r, v) for r, v in zip(r0, v0)]
    p = guide(encoded[0][0], np.array([x for _, x in encoded]))
    best = int(np.argmin(np.abs(np.asarray(p) - 0.5)))
    return r0[best], v0[best]


def _rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, spi, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), \
        math.sin(yaw)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
    ry = np.array([[cp, 0, spi], [0, 1.0, 0], [-spi, 0, cp]])
    rx = np.array([[1.0, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def _rectangle(center: np.ndarray, rotation: np.ndarray, size: tuple[float, float]) -> list[list[float]]:
    a, b = 0.5 * size[0], 0.5 * size[1]
    corners = np.array([[-a, -b, 0], [a, -b, 0], [a, b, 0], [-a, b, 0]]) @ rotation.T + center
    return [[round(float(v), 6) for v in p] for p in corners]


def random_environment(rng: np.random.Generator, s: SamplerSettings) -> Environment:
    """One random training environment (SPEC §1 document, validated)."""
    surfaces: list[dict[str, Any]] = [{"vertices": _rectangle(np.zeros(3), np.eye(3), (1.0, 1.0)), "kind": GROUND}]
    tile = s.tile
    slope = math.radians(rng.uniform(-s.max_slope_deg, s.max_slope_deg)) if rng.random() < s.slope_probability \
        else None
    tilt = math.radians(rng.uniform(0.0, s.max_tilt_deg))
    for i in range(8):
        x = 0.5 + (i + 0.5) * tile
        for j in range(4):
            y = -1.0 + (j + 0.5) * tile
            if slope is None:
                roll, pitch = rng.uniform(-tilt, tilt, size=2)
                z = rng.uniform(-0.03, 0.05)
            else:
                roll, pitch = rng.uniform(-0.08, 0.08), slope + rng.uniform(-0.08, 0.08)
                z = -math.tan(slope) * (x - 0.5) + rng.uniform(-0.02, 0.02)
            size = (tile - 0.01, tile - 0.01) if slope is None else (tile / math.cos(slope) + 0.02, tile - 0.01)
            surfaces.append({"vertices": _rectangle(np.array([x, y, z]), _rotation(roll, pitch, 0.0), size),
                             "kind": GROUND})
    for side in (1.0, -1.0):
        if rng.random() >= s.wall_probability:
            continue
        distance = rng.uniform(*s.wall_distance)
        base_yaw = math.radians(rng.uniform(-s.wall_yaw_deg, s.wall_yaw_deg))
        for k in range(4):
            length = 1.0
            x = -0.5 + (k + 0.5) * length
            y = side * distance + math.tan(base_yaw) * x
            z_mid = 1.1 + (0.0 if slope is None else -math.tan(slope) * max(0.0, x - 0.5))
            lean = math.radians(rng.uniform(-s.wall_lean_deg, s.wall_lean_deg))
            # wall frame: x along the wall, y up (lean), z = normal towards the path (−side)
            yaw = base_yaw + rng.uniform(-0.1, 0.1)
            along = np.array([math.cos(yaw), math.sin(yaw), 0.0])
            normal = np.array([math.sin(yaw) * side, -math.cos(yaw) * side, 0.0])
            up = np.array([0.0, 0.0, 1.0])
            c, sn = math.cos(lean), math.sin(lean)
            up, normal = c * up + sn * normal, -sn * up + c * normal
            y_axis = np.cross(normal, along)
            rotation = np.column_stack([along, y_axis, normal])
            surfaces.append({"vertices": _rectangle(np.array([x, y, z_mid]), rotation, (length - 0.02, 1.6)),
                             "kind": WALL})
    document = {"format": "clamber.environment/1", "name": "dynamics_training", "friction": 0.5,
                "surfaces": surfaces,
                "start": {"left_foot": {"position": [0.0, 0.1, 0.0], "quaternion": [0, 0, 0, 1]},
                          "right_foot": {"position": [0.0, -0.1, 0.0], "quaternion": [0, 0, 0, 1]}},
                "goal": {"position": [0.0, 0.0, 0.0], "radius": 0.2}}
    return environment_from_document(document, source="dynamics-training")


def _footprint_ok(environment: Environment, contact: Contact, size: tuple[float, float]) -> bool:
    a, b = 0.5 * size[0], 0.5 * size[1]
    corners = contact.position + np.array([[-a, -b, 0], [a, -b, 0], [a, b, 0], [-a, b, 0]]) @ contact.rotation.T
    surface = environment.surfaces[contact.surface]
    return bool(np.all(surface.inside_margin(corners) >= -1e-9)
                and np.all(np.abs(surface.signed_distance(corners)) < 1e-6))


def within_reach(stance: Stance, robot: RobotModel) -> bool:
    """Loose reach bounds of Ch. III §3.3 (feet separation, height, no crossing; palms from the shoulders)."""
    reach = robot.reach
    left, right = stance[LEFT_FOOT], stance[RIGHT_FOOT]
    delta = left.position - right.position
    planar = float(np.hypot(delta[0], delta[1]))
    if not reach.foot_distance_min <= planar <= reach.foot_distance_max or abs(delta[2]) > reach.step_height_max:
        return False
    heading = right.yaw
    if -math.sin(heading) * delta[0] + math.cos(heading) * delta[1] < 0.5 * reach.foot_distance_min:
        return False
    hands = [c for c in stance if c.end_effector in HANDS]
    if hands:
        shoulders = robot.shoulder_points(stance.torso_pose(robot.torso_height))
        low, high = reach.palm_distance
        for c in hands:
            if not low <= float(np.linalg.norm(c.position - shoulders[c.end_effector])) <= high:
                return False
    return True


def candidate_transitions(rng: np.random.Generator, environment: Environment, robot: RobotModel, stance: Stance,
                          last_moved: str | None, s: SamplerSettings,
                          per_end_effector: int = 6) -> list[tuple[str, ActionType, Stance]]:
    """Random feasible-looking transitions out of ``stance`` (footprint and reach checked)."""
    out: list[tuple[str, ActionType, Stance]] = []
    for foot in FEET:
        if foot == last_moved:
            continue
        standing = stance[RIGHT_FOOT if foot == LEFT_FOOT else LEFT_FOOT]
        side = 1.0 if foot == LEFT_FOOT else -1.0
        yaw = standing.yaw
        dx = rng.uniform(*s.step_x, size=per_end_effector)
        dy = side * rng.uniform(*s.step_y, size=per_end_effector)
        dyaw = np.radians(rng.uniform(-s.step_yaw_deg, s.step_yaw_deg, size=per_end_effector))
        xs = standing.position[0] + math.cos(yaw) * dx - math.sin(yaw) * dy
        ys = standing.position[1] + math.sin(yaw) * dx + math.cos(yaw) * dy
        found, heights = environment.index.project_down_batch(np.column_stack([xs, ys]), standing.position[2],
                                                             robot.reach.step_height_max)
        for x, y, z, surface, turn in zip(xs, ys, heights, found, dyaw):
            if surface < 0:
                continue
            rotation = frame_from_normal_and_heading(environment.surfaces[surface].normal, float(yaw + turn))
            contact = Contact(foot, np.array([x, y, z]), rotation, int(surface))
            child = stance.replace(contact)
            if _footprint_ok(environment, contact, robot.end_effectors[foot].size) and within_reach(child, robot):
                out.append((foot, ActionType.MOVE, child))
    torso = stance.torso_pose(robot.torso_height)
    shoulders = robot.shoulder_points(torso)
    for hand in HANDS:
        if hand == last_moved:
            continue
        if hand in stance:
            out.append((hand, ActionType.BREAK, stance.without(hand)))
        side = 1.0 if hand == "left_hand" else -1.0
        kind = ActionType.MOVE if hand in stance else ActionType.ADD
        for _ in range(per_end_effector):
            az = math.radians(rng.uniform(*s.palm_azimuth_deg))
            el = math.radians(rng.uniform(*s.palm_elevation_deg))
            local = np.array([math.sin(az) * math.cos(el), side * math.cos(az) * math.cos(el), math.sin(el)])
            c, sn = math.cos(torso[5]), math.sin(torso[5])
            direction = np.array([c * local[0] - sn * local[1], sn * local[0] + c * local[1], local[2]])
            hit = environment.index.raycast(shoulders[hand], direction, robot.reach.palm_distance[1])
            if hit is None:
                continue
            contact = Contact(hand, hit.point, frame_from_normal_up(hit.surface.normal), hit.surface.index)
            child = stance.replace(contact)
            if _footprint_ok(environment, contact, robot.end_effectors[hand].size) and within_reach(child, robot):
                out.append((hand, kind, child))
    return out
