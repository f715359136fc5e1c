"""IK problems of stances and transitions: targets, support polygons, CoM height, critical configurations.

Shared by the feasibility checker (two critical configurations per
transition, Ch. III §3.3) and the motion generator (every frame of the
interpolated transition, Ch. IV §4.3).
"""
from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from clamber.model.robot import RobotModel
from clamber.physics.statics import SupportPolygons, polygon_distance
from clamber.model.types import FEET, Contact, Environment, Stance
from clamber_kinematics.ik import IKResult, IKSettings, WholeBodyIK
from clamber_kinematics.model import Body, stance_base_guess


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

    def solve(self, q0: np.ndarray, support: Stance, extra: dict[str, np.ndarray] | None = None,
              heading: float | None = None, polygon: np.ndarray | None = None,
              max_iterations: int | None = None, com_xy: np.ndarray | None = None,
              loose: frozenset[str] = frozenset(), min_iterations: int = 0) -> IKResult:
        """IK with the ``support`` contacts on their poses, balanced over ``support``, plus ``extra`` targets."""
        targets, polygon, heading = self._problem(support, extra, heading, polygon)
        first = next(iter(extra)) if extra else None
        return self.ik.solve(q0, targets, polygon, self.com_height(support), heading,
                             max_iterations=max_iterations, com_xy=com_xy, first=first, loose=loose,
                             min_iterations=min_iterations)

    def _problem(self, support: Stance, extra: dict[str, np.ndarray] | None, heading: float | None,
                 polygon: np.ndarray | None) -> tuple[dict[str, np.ndarray], np.ndarray, float]:
        """Targets (support + ``extra``), balance polygon and heading of an IK problem, defaults filled in."""
        targets = self.targets(support)
        if extra:
            targets.update(extra)
        if polygon is None:
            polygon = self.polygon(support)
        return targets, polygon, heading_of(support) if heading is None else heading

    def diagnose(self, result: IKResult, support: Stance, extra: dict[str, np.ndarray] | None = None,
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

    def _resolve(self, q0: np.ndarray, support: Stance, extra: dict[str, np.ndarray] | None,
                 heading: float | None, polygon: np.ndarray | None, com_xy: np.ndarray | None,
                 joint_limits: bool = True) -> IKResult:
        targets, polygon, heading = self._problem(support, extra, heading, polygon)
        return self.ik.solve(q0, targets, polygon if len(polygon) else None, self.com_height(support), heading,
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
        """Whether the CoM's XY lies in ``polygon`` (within ``tolerance``, m)."""
        return len(polygon) >= 3 and polygon_distance(polygon, com[:2]) <= tolerance


def heading_of(stance: Stance) -> float:
    return stance.heading if all(f in stance for f in FEET) else 0.0


__all__ = ["StanceSolver", "heading_of"]
