"""Random capture problems of §7.5 (initial conditions and capture poses), for Talos.

One sample is a standing foot, an optional capture contact and a post-push
state ``(r₀, l₀)`` with ``k₀ = 0``:

* **standing foot**: either foot, on a surface tilted up to ``tilt_max_deg``
  (±25° in §7.5) from Z at ``±height_range`` m, any heading;
* **l₀**: magnitude uniform in ``m·[0, momentum_max[option]]`` kg·m/s,
  direction at any azimuth within ``±elevation_deg`` (45°) of the horizontal
  plane. §7.5 draws ``m·[0, 1]`` for every option; with the core's centroidal
  optimiser (no whole-body kinematics, angular momentum only penalised) that
  range makes 90–97 % of the one-step samples capturable, so the one-step
  ranges are widened to ``m·[0, 2.5]``, ``m·[0, 3]``, ``m·[0, 3]`` (other foot,
  same-side palm, opposite-side palm); the zero-step range stays ``m·[0, 1]``;
* **r₀**: the released code's rule adapted to Talos: xy within
  ``±max(com_xy_min, half the foot spread)`` of the feet (the standing foot, or
  the mid-point with the capture foot), z the robot's ``com_height`` above them
  ``±com_z_range``; kept only inside the optimiser's kinematic limits (the CoM
  within ``leg_length`` of ``foot + leg_offset``, within ``arm_length`` of a palm
  from the shoulder offset, at least ``min_height`` above the foot), the Talos
  versions of the code's foot–CoM ≤ 0.8 m and hand–CoM ≤ 0.6 m;
* **other foot**: a step of the transition model's foot set
  (:class:`~clamber.builtin.transition.ContactProjectionConfig`: 7 × 3 × 3
  forward × lateral × yaw offsets from the standing foot) projected at a random
  depth (±``height_range``) and tilt (≤ ``tilt_max_deg``);
* **palms**: a wall plane beside the robot on the palm's side (distance
  ``wall_distance``, tilted up to ``wall_tilt_deg``), hit by one of the
  shoulder's rays, pitch {0, ±5, …, ±40}° × yaw {−20:5:20}° (153 per hand,
  Fig. 7.2); the palm frame is the wall's (z = the wall normal towards the
  robot, x up).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from clamber.builtin.transition import ContactProjectionConfig
from clamber.interfaces.capturability_model import CaptureOption
from clamber.model.geometry import frame_from_normal_and_heading, frame_from_normal_up
from clamber.model.robot import RobotModel
from clamber.model.types import FEET, LEFT_FOOT, LEFT_HAND, RIGHT_FOOT, RIGHT_HAND, Contact
from clamber.physics.centroidal import OptimizerSettings

_STEPS = ContactProjectionConfig()


@dataclass
class SamplerSettings:
    """Ranges of §7.5 (see the module docstring); momenta as multiples of the robot mass (m/s)."""

    tilt_max_deg: float = 25.0
    height_range: float = 0.1
    momentum_max: tuple[float, float, float, float] = (1.0, 2.5, 3.0, 3.0)
    elevation_deg: float = 45.0
    com_xy_min: float = 0.1
    com_z_range: float = 0.1
    step_x: list[float] = field(default_factory=lambda: list(_STEPS.step_x))
    step_y: list[float] = field(default_factory=lambda: list(_STEPS.step_y))
    step_yaw_deg: list[float] = field(default_factory=lambda: list(_STEPS.step_yaw_deg))
    ray_pitch_deg: list[float] = field(default_factory=lambda: [float(a) for a in range(-40, 45, 5)])
    ray_yaw_deg: list[float] = field(default_factory=lambda: [float(a) for a in range(-20, 25, 5)])
    wall_distance: tuple[float, float] = (0.3, 0.9)
    wall_tilt_deg: float = 20.0
    ray_length: float = 1.5
    attempts: int = 200


@dataclass(frozen=True)
class CaptureSample:
    """One sampled capture problem (world frame)."""

    option: CaptureOption
    standing: Contact
    capture: Contact | None
    com: np.ndarray
    linear_momentum: np.ndarray


def _tilted_normal(rng: np.random.Generator, tilt_max: float) -> np.ndarray:
    tilt = math.acos(1.0 - rng.random() * (1.0 - math.cos(tilt_max)))      # uniform on the spherical cap
    azimuth = rng.uniform(-math.pi, math.pi)
    return np.array([math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)])


def _foot(rng: np.random.Generator, name: str, xy: np.ndarray, z: float, heading: float,
          s: SamplerSettings) -> Contact:
    normal = _tilted_normal(rng, math.radians(s.tilt_max_deg))
    return Contact(name, np.array([xy[0], xy[1], z]), frame_from_normal_and_heading(normal, heading), 0)


def _momentum(rng: np.random.Generator, mass: float, top: float, s: SamplerSettings) -> np.ndarray:
    magnitude = rng.uniform(0.0, top) * mass
    azimuth = rng.uniform(-math.pi, math.pi)
    elevation = rng.uniform(-1.0, 1.0) * math.radians(s.elevation_deg)
    return magnitude * np.array([math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
                                 math.sin(elevation)])


def _other_foot(rng: np.random.Generator, standing: Contact, s: SamplerSettings) -> Contact:
    name = LEFT_FOOT if standing.end_effector == RIGHT_FOOT else RIGHT_FOOT
    side = 1.0 if name == LEFT_FOOT else -1.0
    dx, dy = rng.choice(s.step_x), side * rng.choice(s.step_y)
    yaw = standing.yaw + math.radians(float(rng.choice(s.step_yaw_deg)))
    c, si = math.cos(standing.yaw), math.sin(standing.yaw)
    xy = standing.position[:2] + np.array([c * dx - si * dy, si * dx + c * dy])
    z = standing.position[2] + rng.uniform(-s.height_range, s.height_range)
    return _foot(rng, name, xy, z, yaw, s)


def _palm(rng: np.random.Generator, standing: Contact, hand: str, robot: RobotModel,
          s: SamplerSettings) -> Contact | None:
    """A palm on a random wall beside the robot, hit by one of the shoulder's rays; ``None`` when it misses."""
    side = 1.0 if hand == LEFT_HAND else -1.0
    yaw = standing.yaw
    c, si = math.cos(yaw), math.sin(yaw)
    inward = -0.1 if standing.end_effector == LEFT_FOOT else 0.1        # the torso above the feet' mid-point
    torso = np.array([standing.position[0] - si * inward, standing.position[1] + c * inward,
                      standing.position[2] + robot.torso_height, 0.0, 0.0, yaw])
    shoulder = robot.shoulder_points(torso)[hand]
    pitch, ray_yaw = math.radians(float(rng.choice(s.ray_pitch_deg))), math.radians(float(rng.choice(s.ray_yaw_deg)))
    local = np.array([math.sin(ray_yaw) * math.cos(pitch), side * math.cos(ray_yaw) * math.cos(pitch), math.sin(pitch)])
    direction = np.array([c * local[0] - si * local[1], si * local[0] + c * local[1], local[2]])
    lateral = np.array([-si * side, c * side, 0.0])                     # towards the palm's side
    tilt, turn = (math.radians(rng.uniform(-s.wall_tilt_deg, s.wall_tilt_deg)) for _ in range(2))
    outward = math.cos(tilt) * (math.cos(turn) * lateral + math.sin(turn) * np.array([c, si, 0.0])) \
        + math.sin(tilt) * np.array([0.0, 0.0, 1.0])
    point_on_wall = shoulder + rng.uniform(*s.wall_distance) * lateral
    along = float(direction @ outward)
    if along <= 1e-6:
        return None
    distance = float((point_on_wall - shoulder) @ outward) / along
    if not 0.0 < distance <= s.ray_length:
        return None
    return Contact(hand, shoulder + distance * direction, frame_from_normal_up(-outward), 1)


def _com_ok(com: np.ndarray, contacts: list[Contact], optimizer: OptimizerSettings) -> bool:
    for contact in contacts:
        if contact.end_effector in FEET:
            if np.linalg.norm(com - contact.position - [0.0, 0.0, optimizer.leg_offset]) > optimizer.leg_length:
                return False
            if com[2] < contact.position[2] + optimizer.min_height:
                return False
        elif np.linalg.norm(com + [0.0, 0.0, optimizer.shoulder_offset] - contact.position) > optimizer.arm_length:
            return False
    return True


def sample_capture(rng: np.random.Generator, option: CaptureOption, robot: RobotModel,
                   settings: SamplerSettings | None = None,
                   optimizer: OptimizerSettings | None = None) -> CaptureSample:
    """One capture problem of ``option`` (§7.5); ``RuntimeError`` after ``attempts`` rejected draws."""
    s = settings or SamplerSettings()
    optimizer = optimizer or OptimizerSettings()
    for _ in range(s.attempts):
        name = FEET[int(rng.integers(2))]
        heading = rng.uniform(-math.pi, math.pi)
        xy = rng.uniform(-1.0, 1.0, size=2)
        standing = _foot(rng, name, xy, rng.uniform(-s.height_range, s.height_range), heading, s)
        capture: Contact | None = None
        if option == CaptureOption.OTHER_FOOT:
            capture = _other_foot(rng, standing, s)
        elif option != CaptureOption.ZERO_STEP:
            moving_side = LEFT_HAND if name == RIGHT_FOOT else RIGHT_HAND
            other_side = RIGHT_HAND if moving_side == LEFT_HAND else LEFT_HAND
            capture = _palm(rng, standing, moving_side if option == CaptureOption.SAME_SIDE_PALM else other_side,
                            robot, s)
            if capture is None:
                continue
        feet = [standing] + ([capture] if capture is not None and capture.end_effector in FEET else [])
        centre = np.mean([f.position for f in feet], axis=0)
        spread = 0.5 * float(np.max(np.abs(feet[-1].position[:2] - standing.position[:2])))
        half = max(s.com_xy_min, spread)
        com = centre + np.array([rng.uniform(-half, half), rng.uniform(-half, half),
                                 robot.com_height + rng.uniform(-s.com_z_range, s.com_z_range)])
        if not _com_ok(com, [standing] + ([capture] if capture is not None else []), optimizer):
            continue
        return CaptureSample(option, standing, capture, com, _momentum(rng, robot.mass, s.momentum_max[option], s))
    raise RuntimeError(f"no {option.name} sample within the limits in {s.attempts} draws")


__all__ = ["CaptureSample", "SamplerSettings", "sample_capture"]
