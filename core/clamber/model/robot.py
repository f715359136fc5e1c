"""Robot descriptions: footprints, nominal heights, shoulders, reach bounds, URDF.

A robot is described by a YAML file in ``conf/robot/`` (the default is
``talos.yaml``). The numbers there are measured from the URDF shipped in the
PyPI package ``example-robot-data`` (see ``tools/measure_robot.py``).
"""
from __future__ import annotations

import os
import sys
import sysconfig
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from clamber.errors import InputError
from clamber.model.geometry import FloatArray
from clamber.model.types import END_EFFECTORS, FEET, HANDS

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


@dataclass(frozen=True)
class EndEffectorSpec:
    """One end effector: contact footprint and the URDF frame at its centre.

    ``size`` is the rectangle ``(length along the contact x axis, width)`` in m;
    ``link_box`` is the box (m) standing on the footprint that stands for the
    end-effector link in collision checks (Ch. III §3.3). ``frame_offset`` is
    the footprint centre in ``frame`` coordinates (m; the contact frame is
    ``frame`` translated by it, same axes): zero for the feet (the sole frames
    lie on the soles), non-zero where the URDF has no frame on the contact face
    (Talos' palm: the fingertip face lies 0.15 m below ``gripper_*_base_link``).
    An IK target for ``frame`` is the contact pose translated by
    ``-contact_rotation @ frame_offset``.
    """

    name: str
    shape: str
    size: tuple[float, float]
    frame: str
    link_box: tuple[float, float, float]
    frame_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ReachBounds:
    """Loose kinematic bounds (Ch. III §3.3: "a loose bound based on the length of the manipulators").

    Attributes
    ----------
    foot_distance_max
        Largest XY distance between the two foot centres (m).
    foot_distance_min
        Smallest XY distance between the two foot centres (m) (feet must not overlap).
    step_height_max
        Largest height difference between the two feet (m).
    palm_distance
        ``(min, max)`` distance from the approximate shoulder point to a palm contact (m).
    com_offset_max
        Largest horizontal distance (m) between the CoM and the approximate torso
        point of Eq. 3.1 that a whole-body configuration can hold.
    """

    foot_distance_max: float
    foot_distance_min: float
    step_height_max: float
    palm_distance: tuple[float, float]
    com_offset_max: float


@dataclass(frozen=True)
class RobotModel:
    """What the planner needs to know about a robot's body.

    Attributes
    ----------
    name, mass
        Robot name and total mass (kg).
    urdf
        URDF path relative to ``<site-packages>/cmeel.prefix/share`` (or absolute).
    end_effectors
        The four end effectors by name.
    torso_height
        ``z_offset`` of Eq. 3.1: nominal torso (base link) height above the feet (m).
    com_height
        Nominal CoM height above the feet (m).
    shoulders
        Shoulder points in the torso frame of Eq. 3.1 (m), by hand.
    reach
        Loose reach bounds.
    """

    name: str
    mass: float
    urdf: str
    end_effectors: Mapping[str, EndEffectorSpec]
    torso_height: float
    com_height: float
    shoulders: Mapping[str, FloatArray]
    reach: ReachBounds
    extra: Mapping[str, Any] = field(default_factory=dict)

    def shoulder_points(self, torso_pose: FloatArray) -> dict[str, FloatArray]:
        """World positions of the shoulders for a torso pose ``[x, y, z, 0, 0, yaw]`` (Eq. 3.1)."""
        c, s = np.cos(torso_pose[5]), np.sin(torso_pose[5])
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return {hand: torso_pose[:3] + rotation @ offset for hand, offset in self.shoulders.items()}

    def urdf_path(self) -> Path:
        """Absolute URDF path; also points ``ROS_PACKAGE_PATH`` at example-robot-data's meshes.

        Only whole-body strategies call it (a quasi-static plan needs no URDF), so the
        robot-data package is a dependency of the plugins that load the body, not of the core.
        """
        share = ros_share_directory()
        path = Path(self.urdf) if os.path.isabs(self.urdf) else share / self.urdf
        if not path.is_file():
            raise InputError(f"URDF not found at {path}", f"robot {self.name}")
        return path

    def to_document(self) -> dict[str, Any]:
        """The ``robot`` block of a plan file (SPEC §2)."""
        return {"name": self.name, "mass": self.mass,
                "end_effectors": {n: {"shape": e.shape, "size": list(e.size)}
                                  for n, e in self.end_effectors.items()}}


def ros_share_directory() -> Path:
    """``<site-packages>/cmeel.prefix/share``; sets ``ROS_PACKAGE_PATH`` so meshes resolve."""
    candidates = [Path(p) / "cmeel.prefix" / "share" for p in sys.path if p]
    candidates.append(Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share")
    for share in candidates:
        if (share / "example-robot-data").is_dir():
            paths = os.environ.get("ROS_PACKAGE_PATH", "")
            if str(share) not in paths.split(os.pathsep):
                os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join(p for p in (str(share), paths) if p)
            return share
    raise InputError("example-robot-data is not installed (no cmeel.prefix/share/example-robot-data)")


def _require(mapping: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in mapping:
        raise InputError(f"missing field '{key}'", where)
    return mapping[key]


def _vector3(value: Any, where: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InputError(f"expected 3 numbers, got {value!r}", where) from None
    return (x, y, z)


def robot_from_mapping(data: Mapping[str, Any], source: str = "robot") -> RobotModel:
    """Build a :class:`RobotModel` from a ``conf/robot/*.yaml`` mapping."""
    ees = _require(data, "end_effectors", source)
    missing = [ee for ee in END_EFFECTORS if ee not in ees]
    if missing:
        raise InputError(f"end_effectors lacks {missing}", source)
    specs = {}
    for name in END_EFFECTORS:
        entry = ees[name]
        where = f"{source}: end_effectors.{name}"
        specs[name] = EndEffectorSpec(name, str(entry.get("shape", "rectangle")),
                                      tuple(float(v) for v in _require(entry, "size", where)),  # type: ignore[arg-type]
                                      str(_require(entry, "frame", where)),
                                      tuple(float(v) for v in _require(entry, "link_box", where)),  # type: ignore[arg-type]
                                      _vector3(entry.get("frame_offset", (0.0, 0.0, 0.0)), f"{where}.frame_offset"))
    reach = _require(data, "reach", source)
    shoulders = _require(data, "shoulders", source)
    return RobotModel(
        name=str(_require(data, "name", source)),
        mass=float(_require(data, "mass", source)),
        urdf=str(_require(data, "urdf", source)),
        end_effectors=specs,
        torso_height=float(_require(data, "torso_height", source)),
        com_height=float(_require(data, "com_height", source)),
        shoulders={hand: np.asarray(_require(shoulders, hand, f"{source}: shoulders"), dtype=float)
                   for hand in HANDS},
        reach=ReachBounds(
            foot_distance_max=float(_require(reach, "foot_distance_max", source)),
            foot_distance_min=float(_require(reach, "foot_distance_min", source)),
            step_height_max=float(_require(reach, "step_height_max", source)),
            palm_distance=tuple(float(v) for v in _require(reach, "palm_distance", source)),  # type: ignore[arg-type]
            com_offset_max=float(_require(reach, "com_offset_max", source))),
        extra={k: v for k, v in data.items() if k not in {
            "name", "mass", "urdf", "end_effectors", "torso_height", "com_height", "shoulders", "reach"}})


def load_robot(name_or_path: str = "talos") -> RobotModel:
    """Load a robot by builtin name (``conf/robot/<name>.yaml``) or YAML path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = CONF_DIR / "robot" / f"{name_or_path}.yaml"
    if not path.is_file():
        available = sorted(p.stem for p in (CONF_DIR / "robot").glob("*.yaml"))
        raise InputError(f"unknown robot {name_or_path!r}; available: {available}")
    with open(path) as handle:
        data = yaml.safe_load(handle)
    return robot_from_mapping(data, str(path))


__all__ = ["EndEffectorSpec", "ReachBounds", "RobotModel", "load_robot", "robot_from_mapping",
           "ros_share_directory", "FEET", "HANDS"]
