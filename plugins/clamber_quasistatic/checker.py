"""The quasi-static checker: footprint → reach → collision → balance, stopping at the first failure."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Hashable, Sequence

import numpy as np

from clamber.collision import CollisionWorld, link_box_pose
from clamber.geometry import rectangle_corners
from clamber.interfaces import FeasibilityChecker, StrategyConfig
from clamber.statics import contact_patch, polygon_distance, static_equilibrium_polygon
from clamber.types import FEET, LEFT_FOOT, RIGHT_FOOT, ActionType, Stance, Transition


@dataclass
class QuasiStaticConfig(StrategyConfig):
    """Which tests run, and their tolerances.

    Attributes
    ----------
    footprint, reach, collision, balance
        Enable each test.
    footprint_margin
        How far (m) the footprint must stay inside its polygon (0: touching the edge is fine).
    collision_clearance
        Gap (m) between the footprint and the bottom of the end-effector link box.
    friction_edges
        Edges of the linearised friction cone at each footprint corner.
    """

    name: str = "quasistatic"
    footprint: bool = True
    reach: bool = True
    collision: bool = True
    balance: bool = True
    footprint_margin: float = 0.0
    collision_clearance: float = 0.01
    friction_edges: int = 4


class QuasiStatic(FeasibilityChecker):
    """Ch. III §3.3 quasi-static feasibility of a transition.

    Balance: the support set S (the parent stance minus the moving end
    effector, :attr:`Transition.support`) must admit static equilibrium with
    friction cones at the footprint corners (CWC, Caron et al. 2015), for a CoM
    a humanoid can hold at both critical configurations: the static-equilibrium
    polygon of S lies within ``reach.com_offset_max`` of the approximate torso
    point (Eq. 3.1) of the parent stance (lift-off) and of the child stance
    (touch-down). Polygons are cached per support set.
    """

    Config = QuasiStaticConfig
    cost_rank = 1.0
    reasons = ("footprint", "reach", "collision", "balance")

    def __init__(self, config: QuasiStaticConfig, context: Any) -> None:
        super().__init__(config, context)
        env, robot = context.environment, context.robot
        self.surfaces = env.surfaces
        self.robot = robot
        self.world = CollisionWorld(env) if config.collision else None
        self._corners = {ee: rectangle_corners(spec.size) for ee, spec in robot.end_effectors.items()}
        self._polygons: dict[Hashable, np.ndarray] = {}
        tests = [("footprint", self._footprint), ("reach", self._reach),
                 ("collision", self._collision), ("balance", self._balance)]
        self.tests = [(reason, test) for reason, test in tests if getattr(config, reason)]

    def reject(self, transitions: Sequence[Transition]) -> list[str | None]:
        out: list[str | None] = []
        for transition in transitions:
            verdict = None
            for reason, test in self.tests:
                if not test(transition):
                    verdict = reason
                    break
            out.append(verdict)
        return out

    def _footprint(self, t: Transition) -> bool:
        contact = t.contact
        if contact is None:
            return True
        corners = contact.position + self._corners[contact.end_effector] @ contact.rotation.T
        margin = self.surfaces[contact.surface].inside_margin(corners)
        return bool(np.all(margin >= self.config.footprint_margin - 1e-9))  # type: ignore[attr-defined]

    def _reach(self, t: Transition) -> bool:
        return stance_within_reach(t.child.stance, self.robot)

    def _collision(self, t: Transition) -> bool:
        contact = t.contact
        if contact is None or self.world is None:
            return True
        box = self.robot.end_effectors[contact.end_effector].link_box
        center = link_box_pose(contact.position, contact.rotation, box,
                               self.config.collision_clearance)  # type: ignore[attr-defined]
        return not self.world.box_collides(np.asarray(box), contact.rotation, center, ignore=(contact.surface,))

    def _polygon(self, support: Stance) -> np.ndarray:
        key = support.key()
        polygon = self._polygons.get(key)
        if polygon is None:
            patches = [contact_patch(c.position, c.rotation, self.robot.end_effectors[c.end_effector].size,
                                     self.surfaces[c.surface].friction) for c in support]
            polygon = static_equilibrium_polygon(patches, self.robot.mass)
            if len(self._polygons) > 200_000:
                self._polygons.clear()
            self._polygons[key] = polygon
        return polygon

    def _balance(self, t: Transition) -> bool:
        support = t.child.stance if t.action.type is ActionType.BREAK else t.support
        polygon = self._polygon(support)
        if len(polygon) == 0:
            return False
        limit = self.robot.reach.com_offset_max
        return all(polygon_distance(polygon, stance.feet_midpoint[:2]) <= limit
                   for stance in (t.parent.stance, t.child.stance))


def stance_within_reach(stance: Stance, robot: Any) -> bool:
    """Loose reach bounds of Ch. III §3.3 on a whole stance.

    Feet: XY distance between foot centres within ``[foot_distance_min,
    foot_distance_max]``, height difference ≤ ``step_height_max``, and the left
    foot on the left of the right foot (no crossing: positive lateral offset
    in the right foot's frame). Palms: distance from the approximate shoulder
    point (Eq. 3.1) within ``palm_distance``.
    """
    reach = robot.reach
    left, right = stance[LEFT_FOOT], stance[RIGHT_FOOT]
    delta = left.position - right.position
    planar = float(np.hypot(delta[0], delta[1]))
    if not reach.foot_distance_min <= planar <= reach.foot_distance_max:
        return False
    if abs(float(delta[2])) > reach.step_height_max:
        return False
    heading = right.yaw
    lateral = -np.sin(heading) * delta[0] + np.cos(heading) * delta[1]
    if lateral < 0.5 * reach.foot_distance_min:
        return False
    hands = [c for c in stance if c.end_effector not in FEET]
    if hands:
        shoulders = robot.shoulder_points(stance.torso_pose(robot.torso_height))
        low, high = reach.palm_distance
        for hand in hands:
            d = float(np.linalg.norm(hand.position - shoulders[hand.end_effector]))
            if not low <= d <= high:
                return False
    return True


__all__ = ["QuasiStatic", "QuasiStaticConfig", "stance_within_reach"]
