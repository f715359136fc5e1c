"""The plugin's motion generators (registry group ``motion_generator``), built as ``Cls(config, context)``.

* ``interpolation``: IK per frame along interpolated CoM shifts and parabolic
  swings, every frame checked, the first failing one ends the motion
  (:class:`clamber_kinematics.motion.MotionGenerator`, Ch. IV §4.3 without CES);
* ``ces``: the same frames as the initial trajectory of a contact-consistent
  elastic strip (Ch. IV §4.3, Chung and Khatib 2015), optimised as a whole
  under the task priorities (1) joint limits; (2) contacts, balance, collision
  avoidance; (3) smoothing, then checked frame by frame
  (:class:`clamber_kinematics.ces.ElasticStrip`).

Both use the problem's shared support polygons (``context.support_polygons``,
the friction pyramids the planner and the ``kinematics`` checker use).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Sequence

from clamber import interfaces
from clamber.interfaces import PlanningContext, StrategyConfig
from clamber.interfaces.options import option
from clamber.model.types import Action, Stance
from clamber_kinematics.ces import CESSettings, ElasticStrip
from clamber_kinematics.motion import MotionGenerator, MotionResult, MotionSettings


@dataclass
class InterpolationConfig(StrategyConfig):
    """Options of the ``interpolation`` generator (:class:`~clamber_kinematics.motion.MotionSettings`)."""

    name: str = "interpolation"
    dt: float = option(0.05, gt=0)
    shift_time: float = option(0.6, gt=0)
    swing_time: float = option(1.0, gt=0)
    apex: float = option(0.1, ge=0)
    max_iterations: int = option(12, ge=1)
    com_margin: float = option(0.01, ge=0)
    com_tolerance: float = option(1e-3, ge=0)
    clearance: float = option(0.005, ge=0)
    side_clearance: float = option(0.05, ge=0)
    self_collision: bool = True
    env_collision: bool = True
    repair_rounds: int = option(4, ge=0)


@dataclass
class CESConfig(InterpolationConfig):
    """Options of the ``ces`` generator: the interpolation's (its initial trajectory) and the strip's.

    Attributes
    ----------
    iterations
        Sweeps of the whole-trajectory optimisation (the released code: 20).
    step
        Step per end effector of a waypoint's group (0.1: a waypoint holding
        three contacts moves 0.3 of its QP step per sweep, at most 1).
    damping
        Regularisation of the QP step (the released code's damping 0.001).
    downsample
        Keep every ``downsample``-th frame as a waypoint (and every frame where the contacts change).
    max_yaw
        Largest yaw (deg) of the pelvis away from the frame's heading.
    smoothing_weight
        Weight of the internal force pulling a waypoint to its neighbours' mean (lowest priority).
    path_weight
        Weight of a swing frame's place on its interpolated path (below the contacts').
    refinements
        How many times a motion may make a frame that fails its checks a waypoint and sweep the strip
        around it again (``window`` waypoints each side) before it fails.
    window
        Waypoints each side of such a frame swept again.
    """

    name: str = "ces"
    iterations: int = option(20, ge=0)
    step: float = option(0.1, gt=0, le=1)
    damping: float = option(1e-3, ge=0)
    downsample: int = option(5, ge=1)
    max_yaw: float = option(30.0, gt=0, le=180)
    smoothing_weight: float = option(0.01, ge=0)
    path_weight: float = option(10.0, ge=0)
    refinements: int = option(8, ge=0)
    window: int = option(3, ge=1)


def motion_settings_of(config: InterpolationConfig) -> MotionSettings:
    """The :class:`MotionSettings` of a generator's config (the fields they share)."""
    return MotionSettings(**{f.name: getattr(config, f.name) for f in dataclasses.fields(MotionSettings)})


class Interpolation(interfaces.MotionGenerator):
    """Per-frame IK along interpolated shifts and swings; the first failing frame ends the motion."""

    Config = InterpolationConfig

    def __init__(self, config: InterpolationConfig, context: PlanningContext) -> None:
        super().__init__(config, context)
        self.settings = motion_settings_of(config)
        self.generator = MotionGenerator(context.robot, context.environment, self.settings,
                                         polygons=context.support_polygons)
        self.body = self.generator.body

    def generate(self, stances: Sequence[Stance], actions: Sequence[Action],
                 deadline: float | None = None) -> MotionResult:
        return self.generator.generate(stances, actions, deadline=deadline)


class ContactElasticStrip(interfaces.MotionGenerator):
    """Ch. IV's CES: the interpolated frames optimised as one elastic strip, then checked frame by frame."""

    Config = CESConfig

    def __init__(self, config: CESConfig, context: PlanningContext) -> None:
        super().__init__(config, context)
        self.settings = motion_settings_of(config)
        strip = CESSettings(iterations=config.iterations, step=config.step, damping=config.damping,
                            downsample=config.downsample, max_yaw=math.radians(config.max_yaw),
                            smoothing_weight=config.smoothing_weight, path_weight=config.path_weight,
                            refinements=config.refinements, window=config.window)
        interpolation = MotionGenerator(context.robot, context.environment, self.settings,
                                        polygons=context.support_polygons)
        self.strip = ElasticStrip(interpolation, strip)
        self.body = interpolation.body

    def generate(self, stances: Sequence[Stance], actions: Sequence[Action],
                 deadline: float | None = None) -> MotionResult:
        return self.strip.generate(stances, actions, deadline)


GENERATORS: dict[str, type[Any]] = {"interpolation": Interpolation, "ces": ContactElasticStrip}

__all__ = ["CESConfig", "ContactElasticStrip", "GENERATORS", "Interpolation", "InterpolationConfig",
           "motion_settings_of"]
