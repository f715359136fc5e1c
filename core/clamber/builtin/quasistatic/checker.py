"""The quasi-static checker: footprint → reach → collision → balance, stopping at the first failure."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Hashable, Sequence

import numpy as np

from clamber.model.collision import CollisionWorld, boxes_overlap, link_box_pose
from clamber.model.geometry import distances_to_convex_polygon, rectangle_corners
from clamber.interfaces import FeasibilityChecker, StrategyConfig
from clamber.model.types import FEET, LEFT_FOOT, RIGHT_FOOT, ActionType, Stance, Transition
from clamber.interfaces.options import option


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
    """

    name: str = "quasistatic"
    footprint: bool = True
    reach: bool = True
    collision: bool = True
    balance: bool = True
    footprint_margin: float = option(0.0, ge=0)
    collision_clearance: float = option(0.005, ge=0)


class QuasiStatic(FeasibilityChecker):
    """Ch. III §3.3 quasi-static feasibility of a transition.

    Balance: the support set S (the parent stance minus the moving end
    effector, :attr:`Transition.support`) must admit static equilibrium with
    friction cones at the footprint corners (CWC, Caron et al. 2015), for a CoM
    a humanoid can hold at both critical configurations: the static-equilibrium
    polygon of S lies within ``reach.com_offset_max`` of the approximate torso
    point (Eq. 3.1) of the parent stance (lift-off) and of the child stance
    (touch-down). Polygons come from the problem's shared cache
    (:attr:`PlanningContext.support_polygons`).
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
        tests = [("footprint", self._footprint), ("reach", self._reach),
                 ("collision", self._collision), ("balance", self._balance)]
        self.tests = [(reason, test) for reason, test in tests if getattr(config, reason)]

    def reject(self, transitions: Sequence[Transition]) -> list[str | None]:
        verdicts: list[str | None] = [None] * len(transitions)
        alive = list(range(len(transitions)))
        for reason, test in self.tests:
            if not alive:
                break
            passed = test([transitions[i] for i in alive])
            for i, ok in zip(list(alive), passed):
                if not ok:
                    verdicts[i] = reason
            alive = [i for i, ok in zip(alive, passed) if ok]
        return verdicts

    def _footprint(self, batch: Sequence[Transition]) -> list[bool]:
        out = []
        margin = self.config.footprint_margin - 1e-9  # type: ignore[attr-defined]
        for t in batch:
            contact = t.contact
            if contact is None:
                out.append(True)
                continue
            corners = contact.position + self._corners[contact.end_effector] @ contact.rotation.T
            out.append(bool(np.all(self.surfaces[contact.surface].inside_margin(corners) >= margin)))
        return out

    def _reach(self, batch: Sequence[Transition]) -> list[bool]:
        return [stance_within_reach(t.child.stance, self.robot) for t in batch]

    def _collision(self, batch: Sequence[Transition]) -> list[bool]:
        out = []
        clearance = self.config.collision_clearance  # type: ignore[attr-defined]
        for t in batch:
            contact = t.contact
            if contact is None or self.world is None:
                out.append(True)
                continue
            ees = self.robot.end_effectors
            size, center = link_box_pose(contact.position, contact.rotation, ees[contact.end_effector].link_box,
                                         clearance)
            free = not self.world.box_collides(size, contact.rotation, center, ignore=(contact.surface,))
            for other in t.child.stance:
                if not free or other.end_effector == contact.end_effector:
                    continue
                other_size, other_center = link_box_pose(other.position, other.rotation,
                                                         ees[other.end_effector].link_box, clearance)
                free = not boxes_overlap((size, contact.rotation, center),
                                         (other_size, other.rotation, other_center))
            out.append(free)
        return out

    def _balance(self, batch: Sequence[Transition]) -> list[bool]:
        """Group the batch by support set; one polygon and one vectorised distance query per group.

        Adding a contact only adds generators to the wrench cone, so the
        static-equilibrium polygon of the feet in the support is inside that of
        the whole support: candidates the (cheap, often analytic) feet polygon
        already accepts skip the full multi-contact projection.
        """
        groups: dict[Hashable, list[int]] = {}
        supports: dict[Hashable, Stance] = {}
        for i, t in enumerate(batch):
            support = t.child.stance if t.action.type is ActionType.BREAK else t.support
            key = support.key()
            groups.setdefault(key, []).append(i)
            supports[key] = support
        out = [False] * len(batch)
        for key, members in groups.items():
            support = supports[key]
            points = np.array([[batch[i].parent.stance.feet_midpoint[:2], batch[i].child.stance.feet_midpoint[:2]]
                               for i in members]).reshape(-1, 2)
            pending = list(range(len(members)))
            feet = Stance({c.end_effector: c for c in support if c.end_effector in FEET})
            layers = [feet, support] if 0 < len(feet) < len(support) else [support]
            for layer in layers:
                if not pending:
                    break
                ok = self._within_reach_of_polygon(self.context.support_polygons(layer), points, pending)
                for j, value in zip(list(pending), ok):
                    if value:
                        out[members[j]] = True
                pending = [j for j, value in zip(pending, ok) if not value]
        return out

    def _within_reach_of_polygon(self, polygon: np.ndarray, points: np.ndarray, rows: list[int]) -> np.ndarray:
        if len(polygon) < 3:
            return np.zeros(len(rows), dtype=bool)
        pairs = points.reshape(-1, 2, 2)[rows].reshape(-1, 2)
        distances = distances_to_convex_polygon(pairs, polygon)
        return (distances <= self.robot.reach.com_offset_max).reshape(-1, 2).all(axis=1)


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
