"""Contact-consistent elastic strips (CES): a whole-trajectory optimisation of a contact sequence (Ch. IV §4.3).

Ch. IV adapts a plan by deforming its joint trajectory with CES (Chung and
Khatib 2015), an elastic strip (Brock and Khatib 2002) whose configurations
keep their contacts: "each configuration of the trajectory will move its
contact toward the nearest contact region, remain balanced, and avoid
obstacles simultaneously", under the task priorities

1. joint limits;
2. three tasks in parallel: the contacts, balance, collision avoidance;
3. "internal forces" smoothing the trajectory.

Here (:class:`ElasticStrip`):

* the initial trajectory is the interpolation's
  (:class:`~clamber_kinematics.motion.MotionGenerator` with ``keep_going``:
  a frame that fails its checks is kept, not the end of the motion; CES exists
  to repair those), each frame with its IK problem
  (:class:`~clamber_kinematics.motion.FrameTask`);
* it is downsampled to every ``downsample``-th frame (the released code: 5),
  plus every frame where the contacts change, every touch-down and every
  frame the interpolation failed (:class:`Strip`: each waypoint at rest, the
  interpolation's configuration, and its deformation from it);
* ``iterations`` sweeps (20) move each waypoint by a step of one placo QP
  (:class:`StripIK`) scaled by ``step`` × the number of end effectors of its
  group (0.1 each, at most 1), with joint limits hard (1); the contacts held
  (weight 1000) and the touch-down target, the CoM inside the
  static-equilibrium polygon of the contacts held (hard) and collision
  avoidance at level 2: self collisions as hard linear constraints at the
  closest points of the hulls (:class:`SelfAvoidance`), environment
  collisions as pushes (weight ``push_weight``) of the links closer than
  ``push_activation`` to where the checks stop them, along the separating
  normals; at level 3 the internal force, a soft pull (``smoothing_weight``)
  of the joints and the pelvis towards the waypoint's rest deformed as its
  neighbours are, and a swing frame's place on its path (``path_weight``);
  damping ``damping`` (placo regularisation; the released code's 0.001). A
  strip at rest stays at rest: CES keeps the frames the interpolation got
  right;
* the strip is upsampled back to every frame (the interpolation's frames
  deformed as the waypoints around them are, the swing path shifted alike),
  each frame projected onto its contacts by IK from there (the joints and the
  pelvis held where they are) and **checked as the interpolation checks**:
  converged (the first and the last frame hold every contact of the first
  and the last stance), joint limits, CoM in the polygon, no environment or
  self collision (after the same local repair), plus the pelvis within
  ``max_yaw`` (30°) of the frame's heading;
* a frame that fails its checks becomes a waypoint and the strip is swept
  again around it (``window`` waypoints each side; at most ``refinements``
  times a motion); then the first failing frame is the result's
  ``failed_transition`` and ``reason``.
"""
from __future__ import annotations

import bisect
import math
import time
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from clamber.interfaces.motion_generator import TIME_LIMIT
from clamber.model.types import Action, Stance
from clamber_kinematics.avoidance import NearPairs, SelfAvoidance
from clamber_kinematics.ik import IKResult, IKSettings, WholeBodyIK
from clamber_kinematics.motion import FrameTask, MotionGenerator, MotionResult


@dataclass
class CESSettings:
    """Constants of the elastic strip (see the module docstring; defaults: the released code's)."""

    iterations: int = 20
    step: float = 0.1
    damping: float = 1e-3
    downsample: int = 5
    max_yaw: float = math.radians(30.0)
    smoothing_weight: float = 0.01
    path_weight: float = 10.0
    push_weight: float = 100.0
    #: how far (m) beyond where the checks stop it an environment push moves a link
    push_margin: float = 0.02
    #: a link closer than this (m) to where the checks stop it is pushed (before it collides)
    push_activation: float = 0.01
    #: frames failing their checks made waypoints and swept again around (at most this many times a motion)
    refinements: int = 8
    #: waypoints each side of such a frame swept again
    window: int = 3
    #: protective margin (m) between self-collision hulls: no step brings two closer (:class:`SelfAvoidance`)
    self_margin: float = 0.01
    #: hull pairs closer than this (m) get a self-collision constraint
    self_activation: float = 0.02
    #: how far (m) apart two overlapping hulls must move in one step
    self_recovery: float = 0.01


class StripIK(WholeBodyIK):
    """The whole-body IK of the strip: also single QP steps without convergence tests (the sweeps), and the
    self-collision constraints of :class:`SelfAvoidance` (set by :meth:`avoid`)."""

    def __init__(self, body: Any, settings: IKSettings | None = None) -> None:
        super().__init__(body, settings)
        self.avoidance: SelfAvoidance | None = None
        self._halfspaces: Any = None
        self._pairs: Sequence[int] | None = None
        #: the pelvis orientation the steps hold (the strip's rest, deformed), instead of the heading's
        self.orientation: np.ndarray | None = None
        # the strip's level 3 is its internal force alone: no preferred CoM height
        self.com_height.configure("com_height", "soft", 0.0)

    def set_problem(self, q0: np.ndarray, targets: Any, polygon: np.ndarray | None, com_z: float,
                    heading: float, com_xy: np.ndarray | None = None,
                    loose: frozenset[str] = frozenset()) -> None:
        super().set_problem(q0, targets, polygon, com_z, heading, com_xy, loose)
        if self.orientation is not None:
            self.pelvis.R_world_frame = self.orientation
            self._heading = None             # the next problem sets its own

    def avoid(self, q: np.ndarray, recover: bool = True, pairs: Sequence[int] | None = None) -> None:
        """Set the self-collision constraints of a step (or a solve) from ``q`` (:meth:`SelfAvoidance.halfspaces`)."""
        if self.avoidance is None:
            return
        self._pairs = pairs
        A, b = self.avoidance.halfspaces(q, recover, pairs)
        if self._halfspaces is None:
            self._halfspaces = self.solver.add_joint_space_half_spaces_constraint(A, b)
            self._halfspaces.configure("self_avoidance", "hard", 1.0)
        else:
            self._halfspaces.A, self._halfspaces.b = A, b

    def _solve_once(self, q0: np.ndarray) -> np.ndarray:
        """One QP iteration from ``q0`` (set); infeasible with the recovery of overlapping hulls, again
        without it (placo's QPError, a RuntimeError, if still infeasible)."""
        try:
            self.solver.solve(True)
        except RuntimeError:
            if self.avoidance is None:
                raise
            self.robot.state.q = np.array(q0, dtype=float)
            self.robot.update_kinematics()
            self.avoid(q0, recover=False, pairs=self._pairs)
            self.solver.solve(True)
        return np.array(self.robot.state.q, dtype=float)

    def qp_step(self, q0: np.ndarray, targets: dict[str, np.ndarray], polygon: np.ndarray, com_z: float,
                heading: float, pushes: dict[str, np.ndarray], loose: frozenset[str],
                pairs: Sequence[int] | None = None) -> np.ndarray | None:
        """The configuration after one QP iteration from ``q0`` (the tasks of :meth:`solve`, the self-collision
        constraints of ``pairs``), None if it failed."""
        self.avoid(q0, pairs=pairs)
        self.set_problem(q0, targets, polygon, com_z, heading, None, loose)
        extra = []
        for frame, position in pushes.items():
            task = self.solver.add_position_task(frame, np.asarray(position, dtype=float))
            task.configure(f"push_{frame}", "soft", self.settings.push_weight)
            extra.append(task)
        try:
            q: np.ndarray | None = self._solve_once(q0)
        except RuntimeError:            # placo QPError: infeasible constraints
            q = None
        finally:
            for task in extra:
                self.solver.remove_task(task)
        return q


def pelvis_yaw(q: np.ndarray) -> float:
    """Yaw (rad) of the root link of a configuration (``q[3:7]`` = ``[qx, qy, qz, qw]``)."""
    x, y, z, w = (float(v) for v in q[3:7])
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Strip:
    """The elastic strip: its waypoints (frame indices), their configurations at rest (the initial
    trajectory's) and now, and their deformations (:meth:`bend`)."""

    def __init__(self, frames: list[int], initial: MotionResult) -> None:
        self.initial = initial
        self.frames = frames
        self.rest = [np.array(initial.q[i], dtype=float) for i in frames]
        self.q = [q.copy() for q in self.rest]
        self.deformation: list[np.ndarray] = [np.zeros(0)] * len(frames)
        self.offsets: list[dict[str, np.ndarray]] = [{}] * len(frames)

    def insert(self, t: int, q: np.ndarray) -> int:
        """Make frame ``t`` a waypoint (at ``q``) if it is not one; its index among the waypoints."""
        pos = bisect.bisect_left(self.frames, t)
        if pos == len(self.frames) or self.frames[pos] != t:
            self.frames.insert(pos, t)
            self.rest.insert(pos, np.array(self.initial.q[t], dtype=float))
            self.q.insert(pos, np.array(q, dtype=float))
            self.deformation.insert(pos, np.zeros(0))
            self.offsets.insert(pos, {})
        return pos

    def bend(self, indices: Iterable[int], es: "ElasticStrip") -> None:
        """Record the deformations from rest and the moving end effectors' offsets of these waypoints."""
        model = es.body.model
        for w in indices:
            self.deformation[w] = es.pin.difference(model, self.rest[w], self.q[w])
            self.offsets[w] = es.path_offsets(self.q[w], self.initial.tasks[self.frames[w]])

    def start(self, t: int, es: "ElasticStrip") -> tuple[np.ndarray, dict[str, np.ndarray] | None]:
        """Frame ``t``'s configuration on the strip and its moving end effector's place: a waypoint's own, or
        the initial frame deformed as the waypoints around it are (their deformations interpolated, the
        joints clipped to their limits) and its path shifted alike (:meth:`ElasticStrip.shifted_path`)."""
        w = bisect.bisect_right(self.frames, t) - 1
        task = self.initial.tasks[t]
        if self.frames[w] == t:
            return self.q[w], es.shifted_path(task, self.offsets[w], {}, 0.0)
        i, j = self.frames[w], self.frames[w + 1]
        u = (t - i) / (j - i)
        bend = (1.0 - u) * self.deformation[w] + u * self.deformation[w + 1]
        q = es.pin.integrate(es.body.model, np.asarray(self.initial.q[t], dtype=float), bend)
        return es._within_limits(q), es.shifted_path(task, self.offsets[w], self.offsets[w + 1], u)


class ElasticStrip:
    """CES over the frames of an interpolation generator (its solver, collision scene and checks).

    Parameters
    ----------
    interpolation
        The generator of the initial trajectory; its :meth:`~MotionGenerator.check_frame` checks every frame.
    settings
        The strip's constants.
    """

    def __init__(self, interpolation: MotionGenerator, settings: CESSettings | None = None) -> None:
        import pinocchio as pin

        self.pin = pin
        self.settings = settings or CESSettings()
        self.interpolation = interpolation
        self.body = interpolation.body
        self.solver = interpolation.solver
        self.scene = interpolation.scene
        motion = interpolation.settings
        s = self.settings
        ik = IKSettings(max_iterations=motion.max_iterations, com_margin=motion.com_margin,
                        posture_weight=s.smoothing_weight, push_weight=s.push_weight)
        self.ik = StripIK(self.body, ik)              # its own placo solver: the posture task is retargeted
        self.ik.solver.add_regularization_task(s.damping)
        self.base = self.ik.solver.add_position_task(self.body.root_link, np.zeros(3))
        self.base.configure("ces_base", "soft", s.smoothing_weight)
        self._paths: dict[str, Any] = {}
        self._joint_names = self.body.joint_names
        self._problems: dict[int, tuple[FrameTask, dict[str, np.ndarray]]] = {}
        self._heights: dict[int, tuple[FrameTask, float]] = {}
        if motion.self_collision:
            self.ik.avoidance = SelfAvoidance(self.scene, s.self_margin, s.self_activation, s.self_recovery)
        # the environment's broad phase on data of its own (the same clearances as the scene's)
        scene = self.scene
        self._env_data = pin.GeometryData(scene.env_geometry)
        # a body closer than push_activation to where the checks stop it gets pushed
        for mine, theirs in zip(self._env_data.collisionRequests, scene.env_data.collisionRequests):
            mine.security_margin = theirs.security_margin + s.push_activation
        #: per pair, the least distance (m) the checks allow (-clearance for an end-effector body)
        self._env_allowed = np.array([-float(r.security_margin) for r in scene.env_data.collisionRequests])
        self._env_near = NearPairs(scene.model, scene.env_geometry,
                                   [r.security_margin for r in self._env_data.collisionRequests])
        self._self_near = NearPairs(scene.model, scene.self_geometry, [s.self_activation] * len(
            scene.self_geometry.collisionPairs))
        self._posture_weight = s.smoothing_weight

    # ------------------------------------------------------------------ generation

    def generate(self, stances: Sequence[Stance], actions: Sequence[Action],
                 deadline: float | None = None) -> MotionResult:
        """The optimised, checked trajectory through ``stances`` (``actions[k]``: stance k → k + 1).

        Past ``deadline`` (:func:`time.monotonic`) it stops within one strip
        sweep or one frame's projection: ``failed``, reason ``time_limit``.
        """
        begin = time.perf_counter()
        initial = self.interpolation.generate(stances, actions, keep_going=True, deadline=deadline)
        if initial.status != "ok":
            initial.time_s = time.perf_counter() - begin
            return initial
        tasks = initial.tasks
        self._problems, self._heights = {}, {}
        self._env_near.clear()
        self._self_near.clear()
        strip = Strip(sorted(set(self.waypoints(tasks)) | {f for f, _, _, _ in initial.failures}), initial)
        out = MotionResult("ok")
        if not self.optimise(strip.q, [tasks[i] for i in strip.frames], strip.frames, deadline, strip.rest):
            return self._stopped(out, 0, begin)
        strip.bend(range(len(strip.frames)), self)
        refinements = self.settings.refinements
        t = 0
        while t < len(tasks):
            if deadline is not None and time.monotonic() >= deadline:
                return self._stopped(out, max(tasks[t].transition, 0), begin)
            q0, path = strip.start(t, self)
            result = self.project(q0, tasks[t], path)
            failure = self.check(result, tasks[t])
            if failure is None:
                out.q.append(result.q)
                out.com.append(result.com)
                out.transition.append(tasks[t].transition)
                out.in_contact.append(list(tasks[t].contacts.end_effectors))
                t += 1
                continue
            if refinements == 0:
                k = max(tasks[t].transition, 0)
                out.status, out.failed_transition, out.reason = "failed", k, failure
                out.message = f"{self._label(k, actions)}, frame {t}/{len(tasks)}: {failure}"
                detail = self.interpolation._describe(failure, result.q)
                out.message += f" ({detail})" if detail else ""
                out.time_s = time.perf_counter() - begin
                return out
            refinements -= 1
            first = self.refine(strip, t, q0, deadline)
            if first is None:
                return self._stopped(out, max(tasks[t].transition, 0), begin)
            for frames in (out.q, out.com, out.transition, out.in_contact):
                del frames[first:]
            t = first
        out.time_s = time.perf_counter() - begin
        if actions:     # the strip is optimised as a whole: its time, shared out
            out.transition_time_s = [out.time_s / len(actions)] * len(actions)
        return out

    def refine(self, strip: "Strip", t: int, q0: np.ndarray, deadline: float | None) -> int | None:
        """Make frame ``t`` (failed its checks, started from ``q0``) a waypoint and sweep the strip around it
        (``window`` waypoints each side) ``iterations`` times more; the first frame the change affects (None:
        the deadline passed)."""
        pos = strip.insert(t, q0)
        lo, hi = max(0, pos - self.settings.window), min(len(strip.frames), pos + self.settings.window + 1)
        part = strip.q[lo:hi]
        frames = strip.frames[lo:hi]
        if not self.optimise(part, [strip.initial.tasks[i] for i in frames], frames, deadline, strip.rest[lo:hi]):
            return None
        strip.q[lo:hi] = part
        strip.bend(range(lo, hi), self)
        return strip.frames[lo - 1] + 1 if lo > 0 else 0

    def _within_limits(self, q: np.ndarray) -> np.ndarray:
        """``q`` with its joints clipped to their limits (an interpolated deformation may overshoot one)."""
        q = np.asarray(q, dtype=float)
        q[7:] = np.clip(q[7:], self.body.lower[7:], self.body.upper[7:])
        return q

    @staticmethod
    def _stopped(out: MotionResult, k: int, begin: float) -> MotionResult:
        out.status, out.failed_transition, out.reason = "failed", k, TIME_LIMIT
        out.message = f"transition {k}: time limit reached"
        out.time_s = time.perf_counter() - begin
        return out

    @staticmethod
    def _label(k: int, actions: Sequence[Action]) -> str:
        if not actions:
            return "start stance"
        action = actions[k]
        return f"transition {k} ({action.end_effector} {action.type.value})"

    def waypoints(self, tasks: Sequence[FrameTask]) -> list[int]:
        """Frame indices of the strip: every ``downsample``-th, the last, each touch-down and each last frame
        before the contacts change (the frames between two waypoints hold the contacts of the later one)."""
        n = len(tasks)
        keep = {0, n - 1} | set(range(0, n, self.settings.downsample))
        for t in range(n - 1):
            if tasks[t].touch_down or tasks[t].contacts.end_effectors != tasks[t + 1].contacts.end_effectors:
                keep.add(t)
        return sorted(keep)

    # ------------------------------------------------------------------ the strip

    def optimise(self, strip: list[np.ndarray], tasks: Sequence[FrameTask], frames: Sequence[int],
                 deadline: float | None = None, rest: Sequence[np.ndarray] | None = None) -> bool:
        """``iterations`` Gauss-Seidel sweeps of :meth:`step` over the strip (in place); False: the deadline
        passed before the last sweep ended (checked before each waypoint's step).

        ``rest`` is the strip at rest (the initial trajectory's waypoints; default: ``strip`` as given):
        the internal force acts on the deformation from it (:meth:`_between`).
        """
        rest = [q.copy() for q in strip] if rest is None else rest
        self._set_posture_weight(self.settings.smoothing_weight)
        for _ in range(self.settings.iterations):
            for w, task in enumerate(tasks):
                if deadline is not None and time.monotonic() >= deadline:
                    return False
                strip[w] = self.step(strip[w], task, self._between(strip, rest, frames, w))
        return True

    def _between(self, strip: list[np.ndarray], rest: Sequence[np.ndarray], frames: Sequence[int],
                 w: int) -> np.ndarray:
        """The internal force's target of waypoint ``w``: its rest configuration deformed as its neighbours
        are (their deformations from rest interpolated at its frame); at rest, the rest configuration."""
        if w == 0 or w == len(strip) - 1:
            return strip[w]
        model, pin = self.body.model, self.pin
        before, here, after = frames[w - 1], frames[w], frames[w + 1]
        u = (here - before) / (after - before)
        bend = ((1.0 - u) * pin.difference(model, rest[w - 1], strip[w - 1])
                + u * pin.difference(model, rest[w + 1], strip[w + 1]))
        return np.asarray(pin.integrate(model, rest[w], bend), dtype=float)

    def _targets(self, task: FrameTask) -> dict[str, np.ndarray]:
        """The frame's contact targets (URDF frames, 4×4), the touch-down's included; kept per task."""
        cached = self._problems.get(id(task))
        if cached is not None and cached[0] is task:
            return cached[1]
        targets = self.solver.targets(task.contacts)
        if task.touch_down and task.path:
            targets.update(task.path)
        self._problems[id(task)] = (task, targets)
        return targets

    def step(self, q: np.ndarray, task: FrameTask, smooth: np.ndarray) -> np.ndarray:
        """One CES step of a waypoint: a QP step (module docstring) scaled by its group's step."""
        targets = self._targets(task)
        pushes = self._pushes(q, targets, task)
        self._set_smoothing(smooth)
        self._set_paths(None if task.touch_down else task.path)
        pairs = self._self_near.pairs(task, q) if self.ik.avoidance is not None else None
        stepped = self.ik.qp_step(q, targets, task.polygon, self._com_z(task), task.heading, pushes, task.loose,
                                  pairs)
        if stepped is None or not np.all(np.isfinite(stepped)):
            return q
        group = len(task.contacts) + (1 if task.path else 0)
        alpha = min(1.0, self.settings.step * group)
        return np.asarray(self.pin.interpolate(self.body.model, q, stepped, alpha), dtype=float)

    def _com_z(self, task: FrameTask) -> float:
        """The preferred CoM height of a frame (kept per task)."""
        height = self._heights.get(id(task))
        if height is None or height[0] is not task:
            height = self._heights[id(task)] = (task, self.solver.com_height(task.contacts))
        return height[1]

    def _pushes(self, q: np.ndarray, targets: dict[str, np.ndarray], task: FrameTask) -> dict[str, np.ndarray]:
        """Environment-collision avoidance: ``{URDF frame: world target}`` of the links to move at ``q``
        (waypoint ``task``'s, its pairs near it: :class:`NearPairs`). (Self-collision avoidance is a
        constraint of the step: :class:`SelfAvoidance`.)
        """
        scene, pin = self.scene, self.pin
        pushes: dict[str, np.ndarray] = {}
        if not self.interpolation.settings.env_collision or not scene.has_environment:
            return pushes
        near = self._env_near.pairs(task, q)
        if not near:
            return pushes
        geometry, data = scene.env_geometry, self._env_data
        pin.updateGeometryPlacements(scene.model, scene.data, geometry, data, q)
        hits = [k for k in near if pin.computeCollision(geometry, data, k)]
        if hits:
            pin.updateFramePlacements(scene.model, scene.data)
            self._env_pushes({i for ee in targets for i in scene.distal.get(ee, ())}, pushes, hits)
        return pushes

    def _env_pushes(self, skip: set[int], pushes: dict[str, np.ndarray], hits: Sequence[int]) -> None:
        """Add the pushes of the environment pairs ``hits`` (closer than their push activation).

        A free hand or foot moves its end-effector frame, any other body its own
        link's frame (not the root link, as :meth:`CollisionScene.pushes` does: an
        arm in a wall moves the arm), along the separating normal to
        ``push_margin`` beyond where the checks stop it; the bodies of ``skip``
        (held end effectors) stay.
        """
        scene, pin = self.scene, self.pin
        geometry, data = scene.env_geometry, self._env_data
        for k in hits:
            pair = geometry.collisionPairs[k]
            if pair.first in skip:
                continue
            result = pin.computeDistance(geometry, data, k)
            normal = np.asarray(result.normal, dtype=float)            # from the robot body to the obstacle
            length = float(np.linalg.norm(normal))
            if length < 1e-9:
                continue
            frame = scene._distal_frame.get(pair.first, int(geometry.geometryObjects[pair.first].parentFrame))
            name = str(scene.model.frames[frame].name)
            current = np.asarray(scene.data.oMf[frame].translation, dtype=float)
            clear = self._env_allowed[k] + self.settings.push_margin
            step = -normal / length * max(0.0, clear - float(result.min_distance))
            pushes[name] = pushes.get(name, current) + step

    def _set_posture_weight(self, weight: float) -> None:
        """The weight of the pull towards a configuration (joints, pelvis position and orientation)."""
        if weight != self._posture_weight:
            self.ik.posture.configure("posture", "soft", weight)
            self.base.configure("ces_base", "soft", weight)
            self.ik.pelvis.configure("pelvis", "soft", weight)
            self._posture_weight = weight

    def _set_smoothing(self, smooth: np.ndarray) -> None:
        """Pull the joints and the pelvis (position and orientation) towards ``smooth``."""
        self.ik.posture.set_joints(dict(zip(self._joint_names, smooth[7:].tolist())))
        self.base.target_world = np.asarray(smooth[:3], dtype=float)
        self.ik.orientation = self.pin.Quaternion(np.asarray(smooth[3:7], dtype=float)).toRotationMatrix()

    def _set_paths(self, path: dict[str, np.ndarray] | None) -> None:
        """The level-3 targets of a moving end effector (its place on the swing path), or none."""
        path = path or {}
        for ee in list(self._paths):
            if ee not in path:
                self.ik.solver.remove_task(self._paths.pop(ee))
        weight = self.settings.path_weight
        for ee, target in path.items():
            task = self._paths.get(ee)
            if task is None:
                task = self._paths[ee] = self.ik.solver.add_frame_task(self.body.end_effectors[ee].frame, target)
                task.configure(f"path_{ee}", "soft", weight, weight)
            else:
                task.T_world_frame = target

    # ------------------------------------------------------------------ frames

    def path_offsets(self, q: np.ndarray, task: FrameTask) -> dict[str, np.ndarray]:
        """Where the strip put a waypoint's moving end effector: ``{end effector: its URDF frame's position
        minus its place on the path}`` (m; none for a touch-down, which holds its contact)."""
        if not task.path or task.touch_down:
            return {}
        robot = self.ik.robot
        robot.state.q = np.asarray(q, dtype=float)
        robot.update_kinematics()
        return {ee: np.asarray(robot.get_T_world_frame(self.body.end_effectors[ee].frame)[:3, 3]) - target[:3, 3]
                for ee, target in task.path.items()}

    @staticmethod
    def shifted_path(task: FrameTask, before: dict[str, np.ndarray], after: dict[str, np.ndarray],
                     u: float) -> dict[str, np.ndarray] | None:
        """A frame's place on its swing path moved by the strip: the path plus the offsets of the waypoints
        around it (:meth:`path_offsets`) interpolated at ``u`` ∈ [0, 1) (an end effector a waypoint has no
        offset for: none there). None for a frame without a path or a touch-down."""
        if not task.path or task.touch_down:
            return None
        shifted = {}
        for ee, target in task.path.items():
            moved = np.array(target, dtype=float)
            moved[:3, 3] += (1.0 - u) * before.get(ee, np.zeros(3)) + u * after.get(ee, np.zeros(3))
            shifted[ee] = moved
        return shifted

    def project(self, q0: np.ndarray, task: FrameTask, path: dict[str, np.ndarray] | None = None) -> IKResult:
        """A frame from its strip configuration: IK onto its contacts, the joints and the pelvis held softly
        where they are, a moving end effector on ``path`` (level 3, :meth:`shifted_path`) if given, else
        going along with them."""
        self._set_posture_weight(1.0)
        self._set_smoothing(q0)
        self._set_paths(path)
        targets, com_z = self._targets(task), self._com_z(task)
        on_contacts = self.ik.solve(q0, targets, task.polygon, com_z, task.heading, max_iterations=0,
                                    loose=task.loose)
        if on_contacts.converged:        # taken as it is: no step, no constraints to set
            return on_contacts
        self.ik.avoid(q0)
        return self.ik.solve(q0, targets, task.polygon, com_z, task.heading, loose=task.loose)

    def check(self, result: IKResult, task: FrameTask) -> str | None:
        """The interpolation's checks of a frame (after its local repair of a collision) and the yaw check."""
        motion = self.interpolation.settings
        if not result.converged:
            targets = self._targets(task)
            extra = {ee: t for ee, t in targets.items() if ee not in task.contacts} or None
            return self.solver.diagnose(result, task.contacts, extra, heading=task.heading, polygon=task.polygon)
        reason = self.interpolation.check_frame(result, task.polygon)
        if reason in ("env_collision", "self_collision") and motion.repair_rounds > 0:
            extra = task.path if task.touch_down else None
            repaired = self.solver.repair(result, self.scene, task.contacts, extra, heading=task.heading,
                                          polygon=task.polygon, rounds=motion.repair_rounds,
                                          self_collision=motion.self_collision, env_collision=motion.env_collision)
            if repaired.converged:
                result.q, result.com = repaired.q, repaired.com
                reason = self.interpolation.check_frame(result, task.polygon)
        if reason is None and abs(_angle(pelvis_yaw(result.q) - task.heading)) > self.settings.max_yaw:
            reason = "yaw"
        return reason


__all__ = ["CESSettings", "ElasticStrip", "Strip", "StripIK", "pelvis_yaw"]
