"""clamber_kinematics: whole-body kinematics (Ch. III §3.3, Ch. IV §4.3).

* checker ``kinematics``: placo whole-body IK at the two critical
  configurations of every candidate transition, with joint limits, static
  balance (CoM in the support's static-equilibrium polygon), self and
  environment collisions;
* ``clamber motion PLAN``: a joint trajectory along the contact sequence
  (parabolic swings, IK at every frame, whole-trajectory checks), also run by
  ``clamber plan motion=true``;
* motion generators ``interpolation`` and ``ces`` (Ch. IV's contact-consistent
  elastic strips: the whole trajectory optimised, then checked frame by frame),
  chosen by ``clamber motion PLAN method=ces``;
* ``clamber view PLAN``: one self-contained HTML page (meshcat / three.js) with
  the surfaces, the footprints and the robot animated along the trajectory.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from clamber.errors import InputError
from clamber.hookspecs import hookimpl


@dataclass
class KinematicsOptions:
    """The plugin's top-level ``clamber plan`` option (checked before planning).

    Attributes
    ----------
    motion
        Add a whole-body joint trajectory to the plan: ``motion=true``, or
        ``motion={dt: 0.05, ...}`` with :class:`~clamber_kinematics.motion.MotionSettings` fields
        and ``method`` (a registered motion generator: ``interpolation``, the default, or ``ces``)
        with its own options: ``motion={method: ces, iterations: 20}``.
    """

    motion: Any = False

    def __post_init__(self) -> None:
        if isinstance(self.motion, Mapping):
            from clamber_kinematics.commands import motion_request

            motion_request(self.motion, "motion")  # raises InputError naming the key (or the unknown method)
        elif not isinstance(self.motion, bool):
            raise InputError(f"motion={self.motion!r}: expected true, false or a mapping of motion settings")


@hookimpl
def clamber_config_options():  # type: ignore[no-untyped-def]
    return KinematicsOptions


@hookimpl
def clamber_feasibility_checkers():  # type: ignore[no-untyped-def]
    from clamber_kinematics.checker import Kinematics

    return {"kinematics": Kinematics}


@hookimpl
def clamber_motion_generators():  # type: ignore[no-untyped-def]
    from clamber_kinematics.generators import GENERATORS

    return dict(GENERATORS)


@hookimpl
def clamber_commands():  # type: ignore[no-untyped-def]
    from clamber_kinematics.commands import motion_main, view_main

    return {"motion": motion_main, "view": view_main}


@hookimpl
def clamber_plan_finished(document: dict[str, Any], environment: Any, robot: Any,
                          config: dict[str, Any]) -> None:
    if not config.get("motion"):
        return
    from clamber_kinematics.commands import plan_finished

    plan_finished(document, environment, robot, config)
