"""IK problems of stances and transitions: targets, support polygons, CoM height, critical configurations.

Shared by the feasibility checker (two critical configurations per
transition, Ch. III §3.3) and the motion generator (every frame of the
interpolated transition, Ch. IV §4.3).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from clamber.model.robot import RobotModel
from clamber.physics.statics import SupportPolygons, polygon_distance
from clamber.model.types import FEET, Contact, Environment, Stance
from clamber_kinematics.ik import IKResult, IKSettings, WholeBodyIK
from clamber_kinematics.model import Body, stance_base_guess


@dataclass(frozen=True)
class Support:
    """The part of an IK problem its support fixes: the contacts held, their URDF-frame targets,
    their static-equilibrium polygon and the preferred CoM height.

    Built once per parent state and moving end effector by the checker (every candidate of an
    expansion moving that end effector shares it): the solver then sets only the moving
    end effector's target (:class:`~clamber_kinematics.ik.WholeBodyIK` keeps the same arrays).
    """

    stance: Stance
    targets: dict[str, np.ndarray]
    polygon: np.ndarray
    com_z: float
    heading: float


class StanceSolver:
    """Whole-body IK for contact sets of one robot in one environment (polygons cached per support).

    Parameters
    ----------
    body, robot, environment
        The robot's whole body, its planning description, the environment.
    settings
        IK settings.
    polygons
        The support-polygon cache to share (a planning problem's
        ``PlanningContext.support_polygons``); a new one if omitted.
    """

    def __init__(self, body: Body, robot: RobotModel, environment: Environment,
                 settings: IKSettings | None = None, polygons: SupportPolygons | None = None) -> None:
        self.body = body
        self.robot = robot
        self.environment = environment
        self.ik = WholeBodyIK(body, settings)
        self.polygons = polygons if polygons is not None else SupportPolygons(environment, robot)

    # ------------------------------------------------------------------ geometry

    def target(self, contact: Contact, lift: float = 0.0) -> np.ndarray:
        """URDF-frame target (4×4) of a contact, ``lift`` (m) off its surface along the normal."""
        position = contact.position + lift * contact.rotation[:, 2]
        return self.body.frame_target(contact.end_effector, position, contact.rotation)

    def targets(self, contacts: Iterable[Contact]) -> dict[str, np.ndarray]:
        return {c.end_effector: self.target(c) for c in contacts}

    def polygon(self, support: Stance) -> np.ndarray:
        """Static-equilibrium polygon (CCW, k×2) of a contact set (the shared core cache)."""
        return self.polygons(support)

    def com_height(self, contacts: Stance) -> float:
        """Preferred CoM height (m): ``com_height`` above the mean of the feet in ``contacts``."""
        feet = [c.position[2] for c in contacts if c.end_effector in FEET] or [c.position[2] for c in contacts]
        return float(np.mean(feet)) + self.robot.com_height

    # ------------------------------------------------------------------ solves

    def support(self, stance: Stance, polygon: np.ndarray | None = None) -> Support:
        """The :class:`Support` of a contact set (its polygon computed unless given)."""
        return Support(stance, self.targets(stance), self.polygon(stance) if polygon is None else polygon,
                       self.com_height(stance), heading_of(stance))

    def solve(self, q0: np.ndarray, support: Stance | Support, extra: dict[str, np.ndarray] | None = None,
              heading: float | None = None, polygon: np.ndarray | None = None,
              max_iterations: int | None = None, com_xy: np.ndarray | None = None,
              loose: frozenset[str] = frozenset(), min_iterations: int = 0) -> IKResult:
        """IK with the ``support`` contacts on their poses, balanced over ``support``, plus ``extra`` targets."""
        targets, polygon, heading, com_z = self._problem(support, extra, heading, polygon)
        first = next(iter(extra)) if extra else None
        return self.ik.solve(q0, targets, polygon, com_z, heading,
                             max_iterations=max_iterations, com_xy=com_xy, first=first, loose=loose,
                             min_iterations=min_iterations)

    def _problem(self, support: Stance | Support, extra: dict[str, np.ndarray] | None, heading: float | None,
                 polygon: np.ndarray | None) -> tuple[dict[str, np.ndarray], np.ndarray, float, float]:
        """Targets (support + ``extra``), balance polygon, heading and CoM height of an IK problem,
        defaults filled in."""
        if isinstance(support, Support):
            targets = {**support.targets, **extra} if extra else dict(support.targets)
            return (targets, support.polygon if polygon is None else polygon,
                    support.heading if heading is None else heading, support.com_z)
        targets = self.targets(support)
        if extra:
            targets.update(extra)
        if polygon is None:
            polygon = self.polygon(support)
        return targets, polygon, heading_of(support) if heading is None else heading, self.com_height(support)

    def diagnose(self, result: IKResult, support: Stance | Support, extra: dict[str, np.ndarray] | None = None,
                 heading: float | None = None, polygon: np.ndarray | None = None,
                 com_xy: np.ndarray | None = None) -> str:
        """Why a solve did not converge: ``joint_limits`` (it does without them), ``balance``
        (it does without the CoM polygon) or ``ik`` (unreachable)."""
        if result.at_limit:
            free = self._resolve(result.q, support, extra, heading, polygon, com_xy, joint_limits=False)
            if free.converged:
                return "joint_limits"
        unbalanced = self._resolve(result.q, support, extra, heading, np.zeros((0, 2)), com_xy)
        return "balance" if unbalanced.converged else "ik"

    def _resolve(self, q0: np.ndarray, support: Stance | Support, extra: dict[str, np.ndarray] | None,
                 heading: float | None, polygon: np.ndarray | None, com_xy: np.ndarray | None,
                 joint_limits: bool = True) -> IKResult:
        targets, polygon, heading, com_z = self._problem(support, extra, heading, polygon)
        return self.ik.solve(q0, targets, polygon if len(polygon) else None, com_z, heading,
                             max_iterations=6, com_xy=com_xy, joint_limits=joint_limits)

    def repair(self, result: IKResult, scene: Any, support: Stance, extra: dict[str, np.ndarray] | None = None,
               heading: float | None = None, polygon: np.ndarray | None = None,
               com_xy: np.ndarray | None = None, rounds: int = 3, max_iterations: int | None = None,
               self_collision: bool = True, env_collision: bool = True) -> IKResult:
        """Re-solve a converged configuration in collision, pushing the offending links apart.

        Up to ``rounds`` times: three iterations with soft position tasks moving
        the links in collision (with the environment, and with each other) along
        the separating normals (:meth:`CollisionScene.pushes`), then a plain
        solve back onto the contacts; stops as soon as the result is free of
        collisions or the IK stops converging.
        """
        targets = self.targets(support)
        if extra:
            targets.update(extra)
        if polygon is None:
            polygon = self.polygon(support)
        heading = heading_of(support) if heading is None else heading
        for _ in range(rounds):
            pushes: dict[str, np.ndarray] = {}
            for kind, enabled, collides in (("env", env_collision, scene.env_collides),
                                             ("self", self_collision, scene.self_collides)):
                if enabled and collides(result.q):
                    for frame, target in scene.pushes(result.q, keep=targets, self_collision=kind == "self").items():
                        current = scene.frame_position(frame)
                        pushes[frame] = pushes.get(frame, current) + (target - current)
            if not pushes:
                return result
            pushed = self.ik.solve(result.q, targets, polygon, self.com_height(support), heading,
                                   max_iterations=3, com_xy=com_xy, pushes=pushes, min_iterations=3)
            # back onto the contacts, from the pushed configuration
            result = self.ik.solve(pushed.q, targets, polygon, self.com_height(support), heading,
                                   max_iterations=max_iterations, com_xy=com_xy)
            if not result.converged:
                return result
        return result

    def stance_configuration(self, stance: Stance, q0: np.ndarray | None = None,
                             max_iterations: int = 60) -> IKResult:
        """A configuration with every contact of ``stance`` on its pose (from the reference posture)."""
        if q0 is None:
            q0 = stance_base_guess(self.body, self.robot, stance, self.ik.posture_q)
        return self.solve(q0, stance, max_iterations=max_iterations)

    def com_inside(self, com: np.ndarray, polygon: np.ndarray, tolerance: float = 1e-3) -> bool:
        """Whether the CoM's XY lies in ``polygon`` (within ``tolerance``, m).

        A point on the inner side of every edge of a counter-clockwise polygon is inside it (the
        intersection of those half-planes is the polygon's kernel): then the answer is yes at
        once; otherwise :func:`~clamber.physics.statics.polygon_distance` decides.
        """
        if len(polygon) < 3:
            return False
        x, y = float(com[0]), float(com[1])
        vertices = polygon.tolist()
        px, py = vertices[-1]
        for qx, qy in vertices:
            if (qx - px) * (y - py) - (qy - py) * (x - px) < 0.0:
                return polygon_distance(polygon, com[:2]) <= tolerance
            px, py = qx, qy
        return True


def heading_of(stance: Stance) -> float:
    return stance.heading if all(f in stance for f in FEET) else 0.0


__all__ = ["StanceSolver", "Support", "heading_of"]
