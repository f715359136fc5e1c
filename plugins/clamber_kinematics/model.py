"""The robot's whole body: URDF (pinocchio), SRDF (disabled collision pairs, reference posture).

Loaded once per process and per robot description (:func:`load_body`) and
shared by the checker, the motion generator and the viewer. Meshes resolve
through :func:`clamber.model.robot.ros_share_directory` (example-robot-data's
``cmeel.prefix/share``); nothing has to be set up by hand.

Configuration layout (the ``q`` of every function here and of the plan's
``trajectory`` block): ``q[0:3]`` the free-flyer (root link) position in the
world frame (m), ``q[3:7]`` its orientation as a unit quaternion
``[qx, qy, qz, qw]``, ``q[7:]`` the joint angles (rad) in :attr:`Body.joint_names`
order (pinocchio's order of the URDF joints).
"""
from __future__ import annotations

import re
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from clamber.errors import InputError
from clamber.model.robot import RobotModel, ros_share_directory

DEFAULT_POSTURE = "half_sitting"
BASE_LAYOUT = ("x", "y", "z", "qx", "qy", "qz", "qw")

_CACHE: dict[tuple[Any, ...], "Body"] = {}
_LOCK = threading.Lock()


@dataclass
class EndEffectorFrame:
    """The URDF frame of one end effector and the footprint centre in it (``frame_offset``)."""

    name: str
    frame: str
    frame_id: int
    offset: np.ndarray
    distal_geometries: tuple[int, ...]   # collision geometry on the frame's joint subtree


@dataclass
class Body:
    """Pinocchio model and collision geometry of a robot, with its SRDF information.

    Attributes
    ----------
    urdf, srdf
        Files read (``srdf`` None when the robot has none).
    model
        ``pinocchio.Model`` with a free-flyer root.
    geometry
        Collision ``pinocchio.GeometryModel`` with the self-collision pairs:
        every pair minus the SRDF's disabled ones minus pairs already touching
        in the reference posture (conservative meshes of adjacent links).
    reference
        Reference configuration (SRDF ``half_sitting`` if present, else neutral).
    end_effectors
        :class:`EndEffectorFrame` by end-effector name.
    urdf_no_geometry
        The URDF text without ``<visual>``/``<collision>`` (placo loads it in ms).
    """

    urdf: Path
    srdf: Path | None
    model: Any
    geometry: Any
    reference: np.ndarray
    end_effectors: dict[str, EndEffectorFrame]
    urdf_no_geometry: str
    posture_name: str

    @property
    def joint_names(self) -> list[str]:
        """Actuated joint names in ``q[7:]`` order."""
        return [str(n) for n in list(self.model.names)[2:]]

    @property
    def root_link(self) -> str:
        return str(self.model.frames[2].name) if len(self.model.frames) > 2 else "root"

    @property
    def lower(self) -> np.ndarray:
        return np.asarray(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper(self) -> np.ndarray:
        return np.asarray(self.model.upperPositionLimit, dtype=float)

    def frame_target(self, ee: str, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """4×4 target of the end effector's URDF frame for a contact pose (``p − R·frame_offset``)."""
        spec = self.end_effectors[ee]
        target = np.eye(4)
        target[:3, :3] = rotation
        target[:3, 3] = np.asarray(position, dtype=float) - rotation @ spec.offset
        return target


def find_srdf(robot: RobotModel, urdf: Path) -> Path | None:
    """The robot's SRDF: ``srdf`` of the robot YAML (relative to the share folder) or beside the URDF.

    example-robot-data keeps ``<robot>_data/robots/<name>.urdf`` and
    ``<robot>_data/srdf/<name>.srdf``; the SRDF whose name is the longest prefix
    of the URDF's name wins (``talos.srdf`` for ``talos_reduced.urdf``).
    """
    explicit = robot.extra.get("srdf")
    if explicit:
        path = Path(str(explicit))
        if not path.is_absolute():
            path = ros_share_directory() / path
        if not path.is_file():
            raise InputError(f"SRDF not found at {path}", f"robot {robot.name}")
        return path
    folder = urdf.parent.parent / "srdf"
    candidates = sorted(folder.glob("*.srdf")) if folder.is_dir() else []
    matching = [p for p in candidates if urdf.stem.startswith(p.stem)]
    if matching:
        return max(matching, key=lambda p: len(p.stem))
    return candidates[0] if len(candidates) == 1 else None


def _strip_geometry(text: str) -> str:
    return re.sub(r"<(visual|collision)\b.*?</\1>|<(visual|collision)\b[^>]*/>", "", text, flags=re.S)


def _distal(model: Any, geometry: Any, frame_id: int) -> tuple[int, ...]:
    joint = model.frames[frame_id].parentJoint
    subtree = set(model.subtrees[joint])
    return tuple(i for i, g in enumerate(geometry.geometryObjects) if g.parentJoint in subtree)


def load_body(robot: RobotModel) -> Body:
    """Load (once per process) the whole-body model of ``robot``.

    Raises
    ------
    InputError
        Missing or unreadable URDF, or an end-effector frame that the URDF lacks.
    """
    urdf = robot.urdf_path()           # raises InputError when missing; sets ROS_PACKAGE_PATH
    srdf = find_srdf(robot, urdf)
    posture = str(robot.extra.get("posture", DEFAULT_POSTURE))
    key = (str(urdf), str(srdf), posture,
           tuple((n, e.frame, tuple(e.frame_offset)) for n, e in robot.end_effectors.items()))
    with _LOCK:
        body = _CACHE.get(key)
        if body is None:
            body = _load(robot, urdf, srdf, posture)
            _CACHE[key] = body
    return body


def _load(robot: RobotModel, urdf: Path, srdf: Path | None, posture: str) -> Body:
    import pinocchio as pin

    share = ros_share_directory()
    try:
        text = urdf.read_text()
        model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
        geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION,
                                         package_dirs=[str(share), str(urdf.parent)])
    except (OSError, ValueError, RuntimeError) as exc:
        raise InputError(f"cannot load URDF {urdf}: {str(exc).splitlines()[0] if str(exc) else exc}",
                         f"robot {robot.name}") from None
    ees: dict[str, EndEffectorFrame] = {}
    for name, spec in robot.end_effectors.items():
        if not model.existFrame(spec.frame):
            raise InputError(f"end_effectors.{name}.frame {spec.frame!r} is not a frame of {urdf.name}",
                             f"robot {robot.name}")
        fid = int(model.getFrameId(spec.frame))
        ees[name] = EndEffectorFrame(name, spec.frame, fid, np.asarray(spec.frame_offset, dtype=float),
                                     _distal(model, geometry, fid))
    reference = np.array(pin.neutral(model), dtype=float)
    name = "neutral"
    geometry.addAllCollisionPairs()
    if srdf is not None:
        try:
            pin.removeCollisionPairs(model, geometry, str(srdf), False)
            pin.loadReferenceConfigurations(model, str(srdf), False)
        except (RuntimeError, ValueError) as exc:
            raise InputError(f"cannot read SRDF {srdf}: {exc}", f"robot {robot.name}") from None
        refs = model.referenceConfigurations
        if posture in refs:
            reference, name = np.array(refs[posture], dtype=float), posture
        elif len(refs):
            first = list(refs.keys())[0]
            reference, name = np.array(refs[first], dtype=float), str(first)
    # pairs already in contact in the reference posture are adjacent links with conservative meshes
    data, gdata = model.createData(), pin.GeometryData(geometry)
    pin.computeCollisions(model, data, geometry, gdata, reference, False)
    touching = [k for k in range(len(geometry.collisionPairs)) if gdata.collisionResults[k].isCollision()]
    for k in reversed(touching):
        pair = geometry.collisionPairs[k]
        geometry.removeCollisionPair(pin.CollisionPair(pair.first, pair.second))
    return Body(urdf, srdf, model, geometry, reference, ees, _strip_geometry(text), name)


def stance_base_guess(body: Body, robot: RobotModel, stance: Any, posture: np.ndarray | None = None) -> np.ndarray:
    """A posture (default: the reference) with its root placed over a stance (torso pose of Eq. 3.1)."""
    from scipy.spatial.transform import Rotation

    q = (body.reference if posture is None else posture).copy()
    feet = [stance[f] for f in ("left_foot", "right_foot") if f in stance]
    mid = np.mean([c.position for c in feet], axis=0) if feet else np.zeros(3)
    yaw = stance.heading if len(feet) == 2 else 0.0
    q[:3] = mid + np.array([0.0, 0.0, robot.torso_height])
    q[3:7] = Rotation.from_euler("z", yaw).as_quat()
    return q


__all__ = ["BASE_LAYOUT", "Body", "EndEffectorFrame", "find_srdf", "load_body", "stance_base_guess"]
