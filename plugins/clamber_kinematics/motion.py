"""Contact sequence → whole-body joint trajectory (Ch. IV §4.3).

Each transition ``k`` (stance ``k`` → ``k+1``, end effector ``e``) becomes two
quasi-static phases sampled every ``dt`` seconds:

1. *shift* (``shift_time``): every contact of stance ``k`` held, the CoM moved
   (soft task, smoothstep in time) to a point inside the static-equilibrium
   polygon of the support ``stance k \\ {e}`` (skipped when it already is);
2. *swing* (``swing_time``): the support held, the CoM inside its polygon, and ``e``
   along a parabolic arc from its old pose to its new one,
   ``p(s) = (1-σ) p0 + σ p1 + 4 s (1-s) H n`` with ``σ = 3s² - 2s³``, ``n`` the
   normalised sum of the two surface normals and ``H = apex + |(p1 - p0)·n| / 2``
   (the height profile is the parabola ``4s(1-s)H``; as the progress ``σ``
   along the chord starts and ends at rest, it leaves and lands along ``n``
   and clears the higher contact by about ``apex``); the orientation is
   slerped with ``σ``; ``s`` follows a smoothstep in time. For a foot,
   ``H`` grows until the footprint clears the terrain under the chord (the
   highest ground surfaces below it) by ``apex``, and its middle bulges
   ``side_clearance`` away from the other foot. A palm being added goes from
   where the free hand is to ``apex`` off its contact, then straight in along
   the normal (:func:`approach_pose`); a palm being broken retreats ``apex``
   along its normal and is then free.

Every frame is solved by whole-body IK warm-started from the previous one
(:class:`~clamber_kinematics.stances.StanceSolver`, joint limits and the CoM
polygon of the contacts held as constraints) and checked: IK converged, joint
limits, CoM inside the static-equilibrium polygon of the contacts held at that
time, no environment or self collision (a frame in collision is first
repaired locally: the offending links are pushed apart along the separating
normals, in the spirit of the dissertation's obstacle-avoiding local
optimisation). The first failing frame ends the
motion: an *optimization failure* of that transition (Fig. 4.6 counts them).
With ``keep_going`` the generator instead records the failure, keeps the
frame and goes on: the initial trajectory of Ch. IV's CES
(:mod:`clamber_kinematics.ces`), which repairs such frames. Every frame also
records the IK problem it solved (:class:`FrameTask`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from clamber import interfaces
from clamber.interfaces.motion_generator import TIME_LIMIT
from clamber.model.robot import RobotModel
from clamber.physics.statics import SupportPolygons, polygon_distance
from clamber.model.types import FEET, Action, ActionType, Environment, Stance
from clamber_kinematics.collision import CollisionScene
from clamber_kinematics.ik import IKSettings
from clamber_kinematics.model import BASE_LAYOUT, Body, load_body
from clamber_kinematics.stances import StanceSolver, heading_of


@dataclass
class MotionSettings:
    """Timing and shape of the interpolation, and the checks' tolerances.

    Attributes
    ----------
    dt
        Sampling period (s) of the trajectory.
    shift_time, swing_time
        Duration (s) of the CoM shift and of the swing of each transition.
    apex
        Swing height (m) along the surface normals above the straight line
        (plus half the height difference between the contacts).
    max_iterations
        IK iterations per frame.
    com_margin
        CoM margin (m) inside the support polygons (IK constraint); the check
        accepts the CoM on the polygon itself (``com_tolerance``).
    com_tolerance
        Largest distance (m) of the CoM outside the polygon a frame may have.
    clearance
        How deep (m) an end-effector body may touch a surface.
    side_clearance
        Sideways bulge (m) of a foot's swing away from the other foot, mid-swing.
    self_collision, env_collision
        Enable the collision checks.
    repair_rounds
        Local repairs of a frame in collision (links pushed apart along the
        separating normals, :meth:`StanceSolver.repair`); 0: none.
    """

    dt: float = 0.05
    shift_time: float = 0.6
    swing_time: float = 1.0
    apex: float = 0.1
    max_iterations: int = 12
    com_margin: float = 0.01
    com_tolerance: float = 1e-3
    clearance: float = 0.005
    side_clearance: float = 0.05
    self_collision: bool = True
    env_collision: bool = True
    repair_rounds: int = 4


@dataclass
class FrameTask:
    """The IK problem of one frame: what it holds, where the moving end effector goes, its balance.

    Attributes
    ----------
    transition
        Transition index (-1: the initial frame).
    contacts
        The contacts held (the frame's ``in_contact``).
    path
        ``{end effector: URDF-frame target (4×4)}`` of the end effector on its
        way (the swing), or None.
    touch_down
        ``path`` is the end effector's new contact (the last frame of a move or
        an add), not only a point of its way.
    polygon
        Static-equilibrium polygon (CCW, k×2) of ``contacts``.
    heading
        Yaw (rad) the pelvis faces.
    com_xy
        The CoM target of a shift frame, or None.
    loose
        End effectors whose orientation is only a preference (a free hand on its way).
    """

    transition: int
    contacts: Stance
    path: dict[str, np.ndarray] | None
    touch_down: bool
    polygon: np.ndarray
    heading: float
    com_xy: np.ndarray | None = None
    loose: frozenset[str] = frozenset()


@dataclass
class MotionResult(interfaces.JointTrajectory):
    """A generated trajectory, or where it failed (:class:`clamber.interfaces.JointTrajectory`), with timings.

    ``q`` holds one configuration per frame (layout: :mod:`clamber_kinematics.model`);
    ``com[t]`` is frame ``t``'s CoM (m); ``time_s`` the generation time and
    ``transition_time_s`` the time per transition (s); ``tasks[t]`` frame ``t``'s
    IK problem; ``failures`` the failed frames of a ``keep_going`` generation
    (frame index, transition, reason, message).
    """

    com: list[np.ndarray] = field(default_factory=list)
    time_s: float = 0.0
    transition_time_s: list[float] = field(default_factory=list)
    tasks: list[FrameTask] = field(default_factory=list)
    failures: list[tuple[int, int, str, str]] = field(default_factory=list)

    def stats(self) -> dict[str, Any]:
        """The plan's ``stats.motion`` block."""
        out: dict[str, Any] = {"status": self.status, "failed_transition": self.failed_transition,
                               "reason": self.reason, "message": self.message, "frames": len(self.q),
                               "time_s": round(self.time_s, 4)}
        if self.transition_time_s:
            out["time_per_transition_s"] = round(float(np.mean(self.transition_time_s)), 5)
        return out


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def swing_normal(r0: np.ndarray, r1: np.ndarray, normal: np.ndarray | None = None) -> np.ndarray:
    """Unit lift direction of a swing: the normalised sum of the two contact normals (or ``normal``)."""
    n = np.asarray(r0[:, 2] + r1[:, 2] if normal is None else normal, dtype=float)
    norm = float(np.linalg.norm(n))
    return n / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])


def swing_pose(p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, s: float,
               apex: float, normal: np.ndarray | None = None,
               height: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Position and rotation at phase ``s`` ∈ [0, 1] of the parabolic swing (module docstring).

    ``height`` overrides ``H`` (the terrain-aware height of :meth:`MotionGenerator.swing_height`).
    """
    n = swing_normal(r0, r1, normal)
    if height is None:
        height = apex + 0.5 * abs(float((p1 - p0) @ n))
    along = _smoothstep(s)           # progress along the chord: none at lift-off and touch-down
    position = (1.0 - along) * p0 + along * p1 + 4.0 * s * (1.0 - s) * height * n
    rotations = Rotation.from_matrix(np.stack([r0, r1]))
    rotation = Slerp([0.0, 1.0], rotations)([along]).as_matrix()[0]
    return position, rotation


#: phase of a palm's swing at which its straight approach along the contact normal begins
APPROACH_START = 0.7


def approach_pose(p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, s: float,
                  apex: float) -> tuple[np.ndarray, np.ndarray]:
    """A free palm's way to a contact: to ``apex`` off the contact along its normal, then straight in.

    Until ``s = APPROACH_START`` the palm goes (smoothstep) from ``p0`` to the
    pre-contact point ``p1 + apex·n1`` while its orientation turns to ``r1``;
    then it approaches along ``-n1``.
    """
    pre = p1 + apex * r1[:, 2]
    if s < APPROACH_START:
        u = _smoothstep(s / APPROACH_START)
        rotation = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([r0, r1])))([u]).as_matrix()[0]
        return (1.0 - u) * p0 + u * pre, rotation
    u = _smoothstep((s - APPROACH_START) / (1.0 - APPROACH_START))
    return (1.0 - u) * pre + u * p1, r1


class MotionGenerator(interfaces.MotionGenerator):
    """Generates and checks whole-body trajectories for contact sequences in one environment (IK per frame)."""

    def __init__(self, robot: RobotModel, environment: Environment, settings: MotionSettings | None = None,
                 body: Body | None = None, polygons: SupportPolygons | None = None) -> None:
        self.settings = settings or MotionSettings()
        s = self.settings
        self.robot = robot
        self.environment = environment
        self.body = body or load_body(robot)
        ik = IKSettings(max_iterations=s.max_iterations, com_margin=s.com_margin)
        self.solver = StanceSolver(self.body, robot, environment, ik, polygons)
        self.scene = CollisionScene(self.body, environment, clearance=s.clearance)
        self._keep_going = False

    # ------------------------------------------------------------------ checks

    def check_frame(self, result: Any, polygon: np.ndarray) -> str | None:
        """The first failed check of a solved frame: joint_limits, balance, env_collision, self_collision."""
        s = self.settings
        q = result.q
        if np.any(q[7:] < self.body.lower[7:] - 1e-9) or np.any(q[7:] > self.body.upper[7:] + 1e-9):
            return "joint_limits"
        if len(polygon) < 3 or polygon_distance(polygon, result.com[:2]) > s.com_tolerance:
            return "balance"
        return self.scene.check(q, s.self_collision, s.env_collision)

    def _describe(self, reason: str, q: np.ndarray) -> str:
        if reason == "env_collision":
            pairs = self.scene.env_contacts(q)[:2]
            return ", ".join(f"{a} with {b}" for a, b in pairs)
        if reason == "self_collision":
            pairs = self.scene.self_contacts(q)[:2]
            return ", ".join(f"{a} with {b}" for a, b in pairs)
        return ""

    # ------------------------------------------------------------------ generation

    def generate(self, stances: Sequence[Stance], actions: Sequence[Action],
                 keep_going: bool = False, deadline: float | None = None) -> MotionResult:
        """The trajectory through ``stances`` (``actions[k]`` leads from stance ``k`` to ``k+1``).

        With ``keep_going`` a failed frame is kept and recorded in ``failures``
        (the result stays ``ok`` unless a support admits no static equilibrium).
        Past ``deadline`` (:func:`time.monotonic`) it stops before the next
        transition: ``failed`` with reason ``time_limit``.
        """
        begin = time.perf_counter()
        self._keep_going = keep_going
        out = MotionResult("ok")
        if not stances:
            out.status, out.reason, out.message = "failed", "empty", "the plan holds no stance"
            return out
        first = self.solver.stance_configuration(stances[0])
        polygon = self.solver.polygon(stances[0])
        reason = None if first.converged else self.solver.diagnose(first, stances[0])
        reason = reason or self.check_frame(first, polygon)
        if reason is not None:
            detail = self._describe(reason, first.q)
            message = f"start stance: {reason}" + (f" ({detail})" if detail else "")
            if not keep_going:
                return self._fail(out, 0, reason, message, begin)
            out.failures.append((0, 0, reason, message))
        out.tasks.append(FrameTask(-1, stances[0], None, False, polygon, heading_of(stances[0])))
        out.q.append(first.q)
        out.transition.append(-1)
        out.com.append(first.com)
        out.in_contact.append(list(stances[0].end_effectors))
        q = first.q
        for k, action in enumerate(actions):
            if deadline is not None and time.monotonic() >= deadline:
                return self._fail(out, k, TIME_LIMIT, f"transition {k}: time limit reached", begin)
            started = time.perf_counter()
            q, failure = self._transition(k, stances[k], stances[k + 1], action, q, out)
            out.transition_time_s.append(time.perf_counter() - started)
            if failure is not None:
                return self._fail(out, k, failure[0], failure[1], begin)
        out.time_s = time.perf_counter() - begin
        return out

    def _fail(self, out: MotionResult, k: int, reason: str, message: str, begin: float) -> MotionResult:
        out.status, out.failed_transition, out.reason, out.message = "failed", k, reason, message
        out.time_s = time.perf_counter() - begin
        return out

    def _frames(self, duration: float) -> int:
        return max(1, int(math.ceil(duration / self.settings.dt - 1e-9)))

    def _transition(self, k: int, before: Stance, after: Stance, action: Action, q: np.ndarray,
                    out: MotionResult) -> tuple[np.ndarray, tuple[str, str] | None]:
        s = self.settings
        ee, kind = action.end_effector, action.type
        label = f"transition {k} ({ee} {kind.value})"
        support = before.without(ee)
        held_all = self.solver.polygon(before)
        held_support = self.solver.polygon(support)
        if len(held_support) < 3:
            return q, ("balance", f"{label}: its support admits no static equilibrium")
        com = out.com[-1]
        target = self._com_target(com[:2], held_support)
        heading_before, heading_after = heading_of(before), heading_of(after)

        def solve_frame(q0: np.ndarray, contacts: Stance, extra: dict[str, np.ndarray] | None, polygon: np.ndarray,
                        com_xy: np.ndarray | None, heading: float, where: str,
                        loose: frozenset[str] = frozenset(),
                        touch_down: bool = False) -> tuple[np.ndarray, tuple[str, str] | None]:
            # a CoM target is soft: a few iterations more let it follow
            result = self.solver.solve(q0, contacts, extra, heading=heading, polygon=polygon,
                                       com_xy=com_xy, loose=loose, min_iterations=2 if com_xy is not None else 0)
            if not result.converged:
                reason = self.solver.diagnose(result, contacts, extra, heading=heading, polygon=polygon,
                                              com_xy=com_xy)
            else:
                reason = self.check_frame(result, polygon)
                if reason in ("env_collision", "self_collision") and s.repair_rounds > 0:
                    repaired = self.solver.repair(result, self.scene, contacts, extra, heading=heading,
                                                  polygon=polygon, com_xy=com_xy, rounds=s.repair_rounds,
                                                  self_collision=s.self_collision,
                                                  env_collision=s.env_collision)
                    if repaired.converged:
                        result = repaired
                        reason = self.check_frame(result, polygon)
            if reason is not None:
                detail = self._describe(reason, result.q)
                message = f"{label}, {where}: {reason}" + (f" ({detail})" if detail else "")
                if not self._keep_going:
                    return q0, (reason, message)
                out.failures.append((len(out.q), k, reason, message))
                if result.failed or not np.all(np.isfinite(result.q)):
                    result.q, result.com = q0, out.com[-1]      # the QP failed: keep the warm start
            out.tasks.append(FrameTask(k, contacts, extra, touch_down, polygon, heading, com_xy, loose))
            out.q.append(result.q)
            out.transition.append(k)
            out.com.append(result.com)
            out.in_contact.append(list(contacts.end_effectors))
            return result.q, None

        # 1. CoM shift over the support
        if ee in before and float(np.linalg.norm(target - com[:2])) > 1e-3:
            n = self._frames(s.shift_time)
            for i in range(1, n + 1):
                com_xy = com[:2] + _smoothstep(i / n) * (target - com[:2])
                q, failure = solve_frame(q, before, None, held_all, com_xy, heading_before, f"shift frame {i}/{n}")
                if failure:
                    return q, failure
            # settle: hold the target until the CoM is well inside the support (at most shift_time / 2)
            for i in range(1, self._frames(s.shift_time / 2.0) + 1):
                if _inside(out.com[-1][:2], held_support, s.com_margin):
                    break
                q, failure = solve_frame(q, before, None, held_all, target, heading_before, f"settle frame {i}")
                if failure:
                    return q, failure
        # 2. swing
        frame = self.body.end_effectors[ee]
        if kind is ActionType.ADD:
            self.solver.ik.robot.state.q = q
            self.solver.ik.robot.update_kinematics()
            current = self.solver.ik.robot.get_T_world_frame(frame.frame)
            r0 = current[:3, :3]
            p0 = current[:3, 3] + r0 @ frame.offset
        else:
            p0, r0 = before[ee].position, before[ee].rotation
        if kind is ActionType.BREAK:
            p1, r1 = p0 + s.apex * r0[:, 2], r0
            normal = None
        else:
            p1, r1 = after[ee].position, after[ee].rotation
            normal = r1[:, 2] if kind is ActionType.ADD else None
        height = None
        side = np.zeros(3)
        if kind is ActionType.MOVE and ee in FEET:
            height = self.swing_height(ee, p0, r0, p1, r1)
            side = self._away_from_stance_foot(ee, before, p0, p1)
        n = self._frames(s.swing_time)
        for i in range(1, n + 1):
            phase = _smoothstep(i / n)
            heading = heading_before + phase * _angle(heading_after - heading_before)
            if kind is ActionType.BREAK:
                position, rotation = (1.0 - phase) * p0 + phase * p1, r0
            elif kind is ActionType.ADD:
                position, rotation = approach_pose(p0, r0, p1, r1, phase, s.apex)
            else:
                position, rotation = swing_pose(p0, r0, p1, r1, phase, s.apex, normal, height)
                position = position + 4.0 * phase * (1.0 - phase) * side
            extra = {ee: self.body.frame_target(ee, position, rotation)}
            # a free hand on its way to a contact: its orientation matters only for the approach
            loose = frozenset({ee}) if kind is ActionType.ADD and phase < APPROACH_START else frozenset()
            q, failure = solve_frame(q, support, extra, held_support, None, heading, f"swing frame {i}/{n}", loose,
                                     touch_down=i == n and kind is not ActionType.BREAK)
            if failure:
                return q, failure
        return q, None

    def _away_from_stance_foot(self, ee: str, before: Stance, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Horizontal offset (m, ``side_clearance`` long) of a foot swing's middle, away from the other foot."""
        other = before[FEET[1] if ee == FEET[0] else FEET[0]].position
        chord = p1 - p0
        chord[2] = 0.0
        length = float(np.linalg.norm(chord))
        if length < 1e-6:
            return np.zeros(3)
        lateral = np.array([-chord[1], chord[0], 0.0]) / length
        away = 0.5 * (p0 + p1) - other
        sign = 1.0 if float(away @ lateral) >= 0.0 else -1.0
        return sign * self.settings.side_clearance * lateral

    def swing_height(self, ee: str, p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray) -> float:
        """``H`` of a foot swing: the footprint clears the ground under the chord by ``apex · 4s(1-s)``.

        The ground is the highest ground surface under the footprint's circumcircle
        at 15 points of the chord (``s`` in [0.15, 0.85]).
        """
        s = self.settings
        n = swing_normal(r0, r1)
        height = s.apex + 0.5 * abs(float((p1 - p0) @ n))
        if n[2] < 0.3:
            return height
        size = self.robot.end_effectors[ee].size
        radius = 0.5 * math.hypot(size[0], size[1])
        phases = np.linspace(0.15, 0.85, 15)
        along = phases * phases * (3.0 - 2.0 * phases)
        chord = (1.0 - along)[:, None] * p0 + along[:, None] * p1
        offsets = np.array([[0.0, 0.0]] + [[radius * math.cos(a), radius * math.sin(a)]
                                           for a in np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False)])
        xy = (chord[:, None, :2] + offsets[None]).reshape(-1, 2)
        reference = float(max(p0[2], p1[2]))
        _, ground = self.environment.index.project_down_batch(xy, reference, 1.0)
        ground = np.where(np.isfinite(ground), ground, -np.inf).reshape(len(phases), -1).max(axis=1)
        bump = 4.0 * phases * (1.0 - phases)
        # clear the ground by apex * bump(s): the full apex mid-swing, nothing at the contacts
        needed = (ground - chord[:, 2]) / (bump * n[2]) + s.apex / n[2]
        return float(max(height, np.max(needed)))

    @staticmethod
    def _com_target(com: np.ndarray, polygon: np.ndarray, margin: float = 0.03) -> np.ndarray:
        """The CoM XY to hold over a support: ``com`` if it is ``margin`` inside, else towards the centroid."""
        centroid = polygon.mean(axis=0)
        if _inside(com, polygon, margin):
            return np.array(com, dtype=float)
        if not _inside(centroid, polygon, margin):
            return centroid
        lo, hi = 0.0, 1.0
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            if _inside(com + mid * (centroid - com), polygon, margin):
                hi = mid
            else:
                lo = mid
        return com + hi * (centroid - com)


def _inside(point: np.ndarray, polygon: np.ndarray, margin: float) -> bool:
    """Whether an XY point lies ``margin`` (m) inside a CCW convex polygon."""
    if len(polygon) < 3:
        return False
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return bool(np.all(np.einsum("ij,ij->i", normals, point - polygon) <= -margin))


def _angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def trajectory_block(body: Body, result: MotionResult, dt: float) -> dict[str, Any]:
    """The plan's ``trajectory`` block (SPEC §2) of a generated motion.

    ``q[t]`` = root position ``[x, y, z]`` (m) and orientation ``[qx, qy, qz, qw]``
    in the world frame, then the joints of ``joint_names`` (rad). Per frame
    also: ``transition`` (index, -1 for the initial frame), ``in_contact``
    (end effectors held on the contacts of stance ``max(transition, 0)``) and
    ``com`` (m).
    """
    return {
        "dt": float(dt),
        "joint_names": body.joint_names,
        "floating_base": {"link": body.root_link, "layout": list(BASE_LAYOUT)},
        "q": [[round(float(v), 6) for v in q] for q in result.q],
        "transition": list(result.transition),
        "in_contact": [list(names) for names in result.in_contact],
        "com": [[round(float(v), 5) for v in c] for c in result.com],
    }


__all__ = ["FrameTask", "MotionGenerator", "MotionResult", "MotionSettings", "swing_pose", "trajectory_block"]
