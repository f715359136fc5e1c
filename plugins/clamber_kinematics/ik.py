"""Whole-body inverse kinematics with placo (a QP per iteration, on pinocchio).

One :class:`WholeBodyIK` holds one placo ``RobotWrapper`` and one
``KinematicsSolver`` for its whole life; a solve only retargets its tasks.

Each iteration solves, for the configuration step ``Δq``,

* contact end effectors on their poses: position and orientation frame tasks
  (soft, weight ``contact_weight`` ≫ the others, so the QP stays feasible and
  an unreachable pose shows as a residual error);
* joint limits (hard inequalities; placo);
* static balance (hard): the CoM's XY inside the static-equilibrium polygon of
  the support (Bretl & Lall 2008, :func:`clamber.physics.statics.static_equilibrium_polygon`)
  shrunk by ``com_margin`` (placo ``CoMPolygonConstraint``);
* soft regularisation: CoM height ``com_height`` above the supporting feet, an
  upright pelvis facing the stance heading, the reference posture (with the
  arms tucked, :data:`TUCKED_ARMS`); the joints below an end-effector frame
  (the grippers) are held still.

A solve converges when every contact task is within ``position_tolerance`` (m)
and ``orientation_tolerance`` (rad).
"""
from __future__ import annotations

import math
import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping

import numpy as np

from clamber_kinematics.model import Body


#: Talos' free arms: upper arms along the body, forearms raised in front of the chest (hands
#: 1.09 m up, above a raised thigh) instead of the half-sitting arms held out sideways: 0.39 m
#: instead of 0.54 m from the body's mid-plane (the shoulders' width), no self-collision.
TUCKED_ARMS: dict[str, float] = {
    "arm_left_2_joint": 0.05, "arm_left_3_joint": -0.3, "arm_left_4_joint": -1.8,
    "arm_right_2_joint": -0.05, "arm_right_3_joint": 0.3, "arm_right_4_joint": -1.8,
}


@dataclass
class IKSettings:
    """Solver weights and tolerances (see module docstring).

    ``posture_overrides`` replaces joints of the reference posture in the
    posture task (joints the robot lacks are ignored): by default Talos' arms
    are tucked (:data:`TUCKED_ARMS`) so that free arms keep clear of walls.
    """

    max_iterations: int = 8
    position_tolerance: float = 5e-4
    orientation_tolerance: float = 5e-3
    contact_weight: float = 1000.0
    com_margin: float = 0.01
    com_height_weight: float = 0.1
    pelvis_weight: float = 0.1
    posture_weight: float = 0.01
    com_xy_weight: float = 3.0
    push_weight: float = 50.0
    posture_overrides: dict[str, float] = field(default_factory=lambda: dict(TUCKED_ARMS))


@dataclass
class IKResult:
    """Outcome of one solve.

    Attributes
    ----------
    q
        Final configuration (see :mod:`clamber_kinematics.model` for the layout).
    converged
        Every contact within tolerance.
    position_error, orientation_error
        Largest contact errors (m, rad).
    iterations
        QP iterations run.
    com
        World CoM (m) at ``q``.
    at_limit
        Whether some joint ended on one of its limits (within 1e-4 rad).
    failed
        The QP itself failed (infeasible constraints).
    """

    q: np.ndarray
    converged: bool
    position_error: float
    orientation_error: float
    iterations: int
    com: np.ndarray
    at_limit: bool = False
    failed: bool = False


@contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence C++ writes to fd 2 (placo prints warnings while loading)."""
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        sys.stderr.flush()
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


class WholeBodyIK:
    """A reusable placo whole-body IK for one robot.

    Parameters
    ----------
    body
        The loaded robot (:func:`clamber_kinematics.model.load_body`).
    settings
        Weights and tolerances.
    """

    def __init__(self, body: Body, settings: IKSettings | None = None) -> None:
        import placo

        self.placo = placo
        self.body = body
        self.settings = settings or IKSettings()
        with _quiet_stderr():
            self.robot = placo.RobotWrapper(str(body.urdf), placo.Flags.ignore_collisions,
                                            body.urdf_no_geometry)
        if list(self.robot.model.names) != list(body.model.names):
            raise RuntimeError("placo and pinocchio disagree on the joint order")
        self.robot.state.q = body.reference.copy()
        self.robot.update_kinematics()
        solver = placo.KinematicsSolver(self.robot)
        solver.enable_joint_limits(True)
        s = self.settings
        self.solver = solver
        self.posture_q = self.posture_configuration(body, s)
        names = body.joint_names
        self.posture = solver.add_joints_task()
        self.posture.set_joints({n: float(self.posture_q[7 + i]) for i, n in enumerate(names)})
        self.posture.configure("posture", "soft", s.posture_weight)
        # joints below an end-effector frame (Talos' grippers) cannot help a contact: held still,
        # which also keeps the merged hand hulls of the collision checks exact
        model = body.model
        self.held_joints = sorted({str(model.names[j]) for ee in body.end_effectors.values()
                                   for j in model.subtrees[model.frames[ee.frame_id].parentJoint]
                                   if j != model.frames[ee.frame_id].parentJoint})
        for joint in self.held_joints:
            solver.mask_dof(joint)
        self.pelvis = solver.add_orientation_task(body.root_link, np.eye(3))
        self.pelvis.configure("pelvis", "soft", s.pelvis_weight)
        self.com_height = solver.add_com_task(np.zeros(3))
        self.com_height.mask.set_axises("z")
        self.com_height.configure("com_height", "soft", s.com_height_weight)
        self._tasks: dict[str, Any] = {}
        self._com_xy: Any = None
        self._frames = {ee: spec.frame for ee, spec in body.end_effectors.items()}
        self._target_lists: dict[str, list[list[float]]] = {}
        self._loose: set[str] = set()
        self._polygon: Any = None
        # what the tasks hold now: a solve sets only what differs (the siblings of an expansion share
        # their support's targets and polygon, the very same arrays)
        self._task_targets: dict[str, np.ndarray] = {}
        self._lists: dict[str, tuple[np.ndarray, list[list[float]]]] = {}
        self._polygon_of: np.ndarray | None = None
        self._heading: float | None = None
        self._com_z: float | None = None
        self._joint_limits = True
        free = np.ones(model.nq - 7, dtype=bool)
        for joint in self.held_joints:
            free[model.joints[model.getJointId(joint)].idx_q - 7] = False
        self._free = free                        # joints whose limits can stop a solve
        self.lower = body.lower[7:]
        self.upper = body.upper[7:]
        self.solves = 0
        self.iterations = 0

    @staticmethod
    def posture_configuration(body: Body, settings: IKSettings) -> np.ndarray:
        """The reference configuration with ``settings.posture_overrides`` applied (clipped to the limits)."""
        q = body.reference.copy()
        names = body.joint_names
        for joint, value in settings.posture_overrides.items():
            if joint in names:
                i = 7 + names.index(joint)
                q[i] = min(max(float(value), body.lower[i]), body.upper[i])
        return q

    # ------------------------------------------------------------------ tasks

    def _set_targets(self, targets: Mapping[str, np.ndarray], loose: frozenset[str] = frozenset()) -> None:
        for ee in list(self._tasks):
            if ee not in targets:
                self.solver.remove_task(self._tasks.pop(ee))
                self._task_targets.pop(ee, None)
                self._loose.discard(ee)
        w = self.settings.contact_weight
        for ee, target in targets.items():
            task = self._tasks.get(ee)
            if task is None:
                task = self.solver.add_frame_task(self.body.end_effectors[ee].frame, target)
                task.configure(ee, "soft", w, w)
                self._tasks[ee] = task
                self._task_targets[ee] = target
            elif self._task_targets.get(ee) is not target:
                task.T_world_frame = target
                self._task_targets[ee] = target
            if (ee in loose) != (ee in self._loose):
                task.configure(ee, "soft", w, 1.0 if ee in loose else w)
                if ee in loose:
                    self._loose.add(ee)
                else:
                    self._loose.discard(ee)

    def _set_polygon(self, polygon: np.ndarray | None) -> None:
        if polygon is None:
            if self._polygon is not None:
                self.solver.remove_constraint(self._polygon)
                self._polygon = None
                self._polygon_of = None
            return
        if self._polygon is not None and polygon is self._polygon_of:
            return
        clockwise = [np.array(p, dtype=float) for p in np.asarray(polygon)[::-1]]   # placo: clockwise
        if self._polygon is None:
            self._polygon = self.solver.add_com_polygon_constraint(clockwise, self.settings.com_margin)
            self._polygon.configure("com_polygon", "hard", 1.0)
        else:
            self._polygon.polygon = clockwise
        # the same array object is the same polygon (the support-polygon cache never mutates one)
        self._polygon_of = polygon if isinstance(polygon, np.ndarray) else None

    def _set_com_xy(self, com_xy: np.ndarray | None) -> None:
        if com_xy is None:
            if self._com_xy is not None:
                self.solver.remove_task(self._com_xy)
                self._com_xy = None
            return
        target = np.array([float(com_xy[0]), float(com_xy[1]), 0.0])
        if self._com_xy is None:
            self._com_xy = self.solver.add_com_task(target)
            self._com_xy.mask.set_axises("xy")
            self._com_xy.configure("com_xy", "soft", self.settings.com_xy_weight)
        else:
            self._com_xy.target_world = target

    # ------------------------------------------------------------------ solve

    def errors(self, targets: Mapping[str, np.ndarray]) -> tuple[float, float]:
        """Largest position (m) and orientation (rad) error of the frames against ``targets``
        (orientation not counted for the loose targets of the current solve)."""
        pos2, cos = 0.0, 1.0
        for ee, target in targets.items():
            p2, c = self._error(ee, target)
            pos2 = max(pos2, p2)
            if ee not in self._loose:
                cos = min(cos, c)
        return math.sqrt(pos2), math.acos(max(-1.0, min(1.0, cos)))

    def _error(self, ee: str, target: np.ndarray) -> tuple[float, float]:
        """Squared position error (m²) and cos of the angle error of one frame (plain floats: fast)."""
        (a0, a1, a2, ax), (b0, b1, b2, bx), (c0, c1, c2, cx), _ = self.robot.get_T_world_frame(
            self._frames[ee]).tolist()
        (d0, d1, d2, dx), (e0, e1, e2, ex), (f0, f1, f2, fx), _ = self._target_lists[ee]
        p2 = (ax - dx) ** 2 + (bx - ex) ** 2 + (cx - fx) ** 2
        trace = a0 * d0 + a1 * d1 + a2 * d2 + b0 * e0 + b1 * e1 + b2 * e2 + c0 * f0 + c1 * f1 + c2 * f2
        return p2, (trace - 1.0) / 2.0

    def _converged(self, targets: Mapping[str, np.ndarray], first: str | None) -> tuple[bool, float, float]:
        """Whether every target is within tolerance, the test of :meth:`errors` target by target
        (square root and arc cosine are monotonic: the largest error is within tolerance exactly
        when each is), stopping at the first one out; ``first`` (the likeliest laggard) goes first.
        When they all are, also the largest errors, as :meth:`errors` gives them (NaN otherwise)."""
        s = self.settings
        tol, rot_tol = s.position_tolerance, s.orientation_tolerance
        loose = self._loose
        pos2, cos = 0.0, 1.0
        if first is not None:
            p2, c = self._error(first, targets[first])
            if first in loose:
                c = 1.0
            if p2 > tol ** 2 or c < math.cos(rot_tol):
                return False, math.nan, math.nan
            if math.sqrt(p2) > tol or math.acos(max(-1.0, min(1.0, c))) > rot_tol:
                return False, math.nan, math.nan
            pos2, cos = max(pos2, p2), min(cos, c)
        for ee in targets:
            if ee == first:
                continue
            p2, c = self._error(ee, targets[ee])
            if math.sqrt(p2) > tol or (ee not in loose and math.acos(max(-1.0, min(1.0, c))) > rot_tol):
                return False, math.nan, math.nan
            pos2 = max(pos2, p2)
            if ee not in loose:
                cos = min(cos, c)
        return True, math.sqrt(pos2), math.acos(max(-1.0, min(1.0, cos)))

    def set_problem(self, q0: np.ndarray, targets: Mapping[str, np.ndarray], polygon: np.ndarray | None,
                    com_z: float, heading: float, com_xy: np.ndarray | None = None,
                    loose: frozenset[str] = frozenset()) -> None:
        """Warm-start the robot at ``q0`` and set every task of :meth:`solve` (contacts, balance, heading, CoM)."""
        self.robot.state.q = np.array(q0, dtype=float)
        self.robot.update_kinematics()
        self._set_targets(targets, loose)
        self._set_polygon(polygon)
        if heading != self._heading:
            c, si = math.cos(heading), math.sin(heading)
            self.pelvis.R_world_frame = np.array([[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]])
            self._heading = heading
        if com_z != self._com_z:
            self.com_height.target_world = np.array([0.0, 0.0, com_z])
            self._com_z = com_z
        self._set_com_xy(com_xy)

    def solve(self, q0: np.ndarray, targets: Mapping[str, np.ndarray], polygon: np.ndarray | None,
              com_z: float, heading: float, max_iterations: int | None = None,
              com_xy: np.ndarray | None = None, joint_limits: bool = True,
              pushes: Mapping[str, np.ndarray] | None = None, min_iterations: int = 0,
              first: str | None = None, loose: frozenset[str] = frozenset()) -> IKResult:
        """Solve from ``q0`` for the frame ``targets`` (4×4, see :meth:`Body.frame_target`).

        Parameters
        ----------
        q0
            Warm start.
        targets
            URDF-frame targets by end effector; the others are free.
        polygon
            CCW XY polygon (k×2, m) the CoM must stay in, or None for no balance constraint.
        com_z
            Preferred CoM height (m, world).
        heading
            Yaw (rad) the pelvis should face.
        max_iterations
            Override of the settings' iteration cap.
        com_xy
            Optional soft target (m) for the CoM's XY (motion generation).
        joint_limits
            Enforce the joint limits (off only to diagnose a failure).
        pushes
            Soft position targets (m) of URDF frames, weight ``push_weight``:
            moves out of a collision (:meth:`CollisionScene.pushes`).
        min_iterations
            Iterations to run even when the contacts are already within tolerance.
        first
            The target most likely off (the moving end effector): tested first each iteration.
        loose
            Targets whose orientation is only a preference (weight 1): a free hand on its way.
        """
        s = self.settings
        robot = self.robot
        self.set_problem(q0, targets, polygon, com_z, heading, com_xy, loose)
        if joint_limits != self._joint_limits:
            self.solver.enable_joint_limits(joint_limits)
            self._joint_limits = joint_limits
        extra_tasks = []
        for frame, position in (pushes or {}).items():
            task = self.solver.add_position_task(frame, np.asarray(position, dtype=float))
            task.configure(f"push_{frame}", "soft", s.push_weight)
            extra_tasks.append(task)
        limit = s.max_iterations if max_iterations is None else max_iterations
        self._target_lists = {ee: self._target_list(ee, t) for ee, t in targets.items()}
        done, pos, rot = self._converged(targets, first)
        iterations, failed = 0, False
        self.solves += 1
        while iterations < limit and (iterations < min_iterations or not done):
            try:
                self.solver.solve(True)
            except RuntimeError:            # placo QPError: infeasible constraints
                failed = True
                break
            robot.update_kinematics()
            iterations += 1
            done, pos, rot = self._converged(targets, first)
        self.iterations += iterations
        for task in extra_tasks:
            self.solver.remove_task(task)
        q = np.array(robot.state.q, dtype=float)
        joints = q[7:]
        at_limit = bool(np.any(self._free & ((joints <= self.lower + 1e-4) | (joints >= self.upper - 1e-4))))
        if not done:
            pos, rot = self.errors(targets)
        converged = not failed and done
        return IKResult(q, converged, pos, rot, iterations, np.array(robot.com_world(), dtype=float),
                        at_limit, failed)

    def _target_list(self, ee: str, target: np.ndarray) -> list[list[float]]:
        """``target.tolist()``, kept while the same array is the end effector's target."""
        cached = self._lists.get(ee)
        if cached is not None and cached[0] is target:
            return cached[1]
        values = target.tolist()
        self._lists[ee] = (target, values)
        return values

    def com_at(self, q: np.ndarray) -> np.ndarray:
        """World CoM (m) at ``q``."""
        self.robot.state.q = np.array(q, dtype=float)
        self.robot.update_kinematics()
        return np.array(self.robot.com_world(), dtype=float)


__all__ = ["IKResult", "IKSettings", "WholeBodyIK"]
