"""The quasi-static checker: footprint → reach → collision → balance, stopping at the first failure."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Hashable, Sequence

import numpy as np

from clamber.model.collision import CollisionWorld, boxes_overlap, link_box_pose
from clamber.model.geometry import distances_to_convex_polygon, polygon_halfplanes, rectangle_corners
from clamber.interfaces import FeasibilityChecker, StrategyConfig
from clamber.model.types import FEET, LEFT_FOOT, RIGHT_FOOT, ActionType, Contact, Stance, Transition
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
        self._ee_index = {ee: k for k, ee in enumerate(robot.end_effectors)}
        self._corners = np.array([rectangle_corners(spec.size) for spec in robot.end_effectors.values()])
        clearance = config.collision_clearance
        boxes = [link_box_pose(np.zeros(3), np.eye(3), spec.link_box, clearance) for spec in robot.end_effectors.values()]
        self._box_sizes = np.array([size for size, _ in boxes])
        self._box_lift = np.array([center[2] for _, center in boxes])      # centre height above the contact
        self._fcl_boxes: dict = {}
        self._polygon_halfplanes: dict[int, tuple] = {}
        self._surface_frames = _surface_frames(env.surfaces)
        self.tests = [(reason, getattr(self, f"_{reason}")) for reason in self.reasons if getattr(config, reason)]

    def reject(self, transitions: Sequence[Transition]) -> list[str | None]:
        verdicts: list[str | None] = [None] * len(transitions)
        alive = list(range(len(transitions)))
        for reason, test in self.tests:
            if not alive:
                break
            passed = test([transitions[i] for i in alive])
            kept = []
            for i, ok in zip(alive, passed):
                if ok:
                    kept.append(i)
                else:
                    verdicts[i] = reason
            alive = kept
        return verdicts

    def _moved(self, batch: Sequence[Transition]) -> tuple[list[int], list[Contact]]:
        """Rows of the batch that place a contact (move or add), and those contacts."""
        rows, contacts = [], []
        for i, t in enumerate(batch):
            contact = t.contact
            if contact is not None:
                rows.append(i)
                contacts.append(contact)
        return rows, contacts

    def _footprint(self, batch: Sequence[Transition]) -> np.ndarray:
        """All footprint corners of the batch against their surfaces' half-planes at once."""
        ok = np.ones(len(batch), dtype=bool)
        rows, contacts = self._moved(batch)
        if not rows:
            return ok
        positions = np.array([c.position for c in contacts])
        rotations = np.array([c.rotation for c in contacts])
        corners = positions[:, None, :] + self._corners[[self._ee_index[c.end_effector] for c in contacts]] \
            @ np.transpose(rotations, (0, 2, 1))
        origins, frames, normals, offsets = self._surface_frames
        surfaces = np.array([c.surface for c in contacts])
        local = ((corners - origins[surfaces][:, None, :]) @ frames[surfaces])[..., :2]     # (m, 4, 2)
        slack = np.einsum("mkd,med->mke", local, normals[surfaces]) - offsets[surfaces][:, None, :]
        margin = self.config.footprint_margin - 1e-9  # type: ignore[attr-defined]
        ok[rows] = -slack.max(axis=(1, 2)) >= margin
        return ok

    def _reach(self, batch: Sequence[Transition]) -> np.ndarray:
        return stances_within_reach([t.child.stance for t in batch], self.robot)

    def _collision(self, batch: Sequence[Transition]) -> np.ndarray:
        """The placed link boxes against the environment (one batched query), then against the other end effectors."""
        ok = np.ones(len(batch), dtype=bool)
        rows, contacts = self._moved(batch)
        if not rows or self.world is None:
            return ok
        index = np.array([self._ee_index[c.end_effector] for c in contacts])
        rotations = np.array([c.rotation for c in contacts])
        centers = np.array([c.position for c in contacts]) + rotations[:, :, 2] * self._box_lift[index][:, None]
        sizes = self._box_sizes[index]
        free = ~self.world.boxes_collide(sizes, rotations, centers, np.array([c.surface for c in contacts]))
        pairs, others = [], []
        for k in np.flatnonzero(free).tolist():
            moved = contacts[k].end_effector
            for other in batch[rows[k]].child.stance:
                if other.end_effector != moved:
                    pairs.append(k)
                    others.append(other)
        if pairs:
            other_index = np.array([self._ee_index[c.end_effector] for c in others])
            other_rotations = np.array([c.rotation for c in others])
            other_centers = np.array([c.position for c in others]) \
                + other_rotations[:, :, 2] * self._box_lift[other_index][:, None]
            pairs_a = np.array(pairs)
            hit = boxes_overlap(sizes[pairs_a], rotations[pairs_a], centers[pairs_a],
                                self._box_sizes[other_index], other_rotations, other_centers, self._fcl_boxes)
            free[pairs_a[hit]] = False
        ok[rows] = free
        return ok

    def _balance(self, batch: Sequence[Transition]) -> np.ndarray:
        """Group the batch by support set; one polygon and one vectorised distance query per group.

        The support of a candidate is its parent stance minus the moving end
        effector, so candidates are grouped by (parent stance, end effector) and
        each support is built once. Adding a contact only adds generators to
        the wrench cone, so the static-equilibrium polygon of the feet in the
        support is inside that of the whole support: candidates the (cheap,
        often analytic) feet polygon already accepts skip the full
        multi-contact projection.
        """
        groups: dict[Hashable, list[int]] = {}
        for i, t in enumerate(batch):
            groups.setdefault((id(t.parent.stance), t.action.end_effector, t.action.type is ActionType.BREAK),
                              []).append(i)
        out = np.zeros(len(batch), dtype=bool)
        for (_, _, breaks), members in groups.items():
            first = batch[members[0]]
            support = first.child.stance if breaks else first.support
            points = np.empty((len(members), 2, 2))
            points[:, 0] = first.parent.stance.feet_midpoint[:2]
            points[:, 1] = [batch[i].child.stance.feet_midpoint[:2] for i in members]
            pending = np.arange(len(members))
            feet = Stance({c.end_effector: c for c in support if c.end_effector in FEET})
            layers = [feet, support] if 0 < len(feet) < len(support) else [support]
            for layer in layers:
                if not len(pending):
                    break
                ok = self._within_reach_of_polygon(self.context.support_polygons(layer), points[pending])
                out[np.asarray(members)[pending[ok]]] = True
                pending = pending[~ok]
        return out

    def _within_reach_of_polygon(self, polygon: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """Whether both points of each pair (p×2×2) lie within ``com_offset_max`` of the polygon.

        Points inside the polygon's half-planes are at distance 0, and a point
        farther than the radius past one edge's line is farther than the radius
        from the polygon; only the points between go to
        :func:`distances_to_convex_polygon`.
        """
        if len(polygon) < 3:
            return np.zeros(len(pairs), dtype=bool)
        radius = self.robot.reach.com_offset_max
        normals, offsets = self._halfplanes(polygon)
        points = pairs.reshape(-1, 2)
        past = (points @ normals.T - offsets).max(axis=1)
        within = past <= 0.0
        unsure = np.flatnonzero(~within & (past <= radius))
        if len(unsure):
            within[unsure] = distances_to_convex_polygon(points[unsure], polygon) <= radius
        return within.reshape(-1, 2).all(axis=1)

    def _halfplanes(self, polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Half-planes of a cached support polygon (kept while the polygon object is alive in the cache)."""
        entry = self._polygon_halfplanes.get(id(polygon))
        if entry is None or entry[0] is not polygon:
            if len(self._polygon_halfplanes) > 100_000:
                self._polygon_halfplanes.clear()
            entry = self._polygon_halfplanes[id(polygon)] = (polygon, polygon_halfplanes(polygon))
        return entry[1]


def stances_within_reach(stances: Sequence[Stance], robot: Any) -> np.ndarray:
    """Loose reach bounds of Ch. III §3.3 on a batch of stances (bool per stance).

    Feet: XY distance between foot centres within ``[foot_distance_min,
    foot_distance_max]``, height difference ≤ ``step_height_max``, and the left
    foot on the left of the right foot (no crossing: lateral offset ≥ half the
    minimum distance in the right foot's frame). Palms: distance from the
    approximate shoulder point (Eq. 3.1) within ``palm_distance``.
    """
    reach = robot.reach
    n = len(stances)
    if n == 0:
        return np.zeros(0, dtype=bool)
    lefts = [s[LEFT_FOOT] for s in stances]
    rights = [s[RIGHT_FOOT] for s in stances]
    left = np.array([c.position for c in lefts])
    right = np.array([c.position for c in rights])
    left_yaw = np.array([c.yaw for c in lefts])
    right_yaw = np.array([c.yaw for c in rights])
    delta = left - right
    planar = np.hypot(delta[:, 0], delta[:, 1])
    lateral = -np.sin(right_yaw) * delta[:, 0] + np.cos(right_yaw) * delta[:, 1]
    ok = ((reach.foot_distance_min <= planar) & (planar <= reach.foot_distance_max)
          & (np.abs(delta[:, 2]) <= reach.step_height_max) & (lateral >= 0.5 * reach.foot_distance_min))
    rows, hands, offsets = [], [], []
    for i, stance in enumerate(stances):
        if len(stance) > 2 and ok[i]:
            for contact in stance:
                if contact.end_effector not in FEET:
                    rows.append(i)
                    hands.append(contact.position)
                    offsets.append(robot.shoulders[contact.end_effector])
    if rows:
        index = np.array(rows)
        heading = np.arctan2(np.sin(left_yaw[index]) + np.sin(right_yaw[index]),
                             np.cos(left_yaw[index]) + np.cos(right_yaw[index]))
        offsets_a = np.array(offsets, dtype=float)
        cos, sin = np.cos(heading), np.sin(heading)
        mid = 0.5 * (left[index] + right[index])
        shoulders = np.column_stack([mid[:, 0] + cos * offsets_a[:, 0] - sin * offsets_a[:, 1],
                                     mid[:, 1] + sin * offsets_a[:, 0] + cos * offsets_a[:, 1],
                                     mid[:, 2] + robot.torso_height + offsets_a[:, 2]])
        distance = np.linalg.norm(np.array(hands) - shoulders, axis=1)
        low, high = reach.palm_distance
        bad = index[(distance < low) | (distance > high)]
        ok[bad] = False
    return ok


def _surface_frames(surfaces: Sequence[Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Origins (s×3), frames (s×3×3) and padded half-planes (s×e×2, s×e) of all surfaces, for batched lookups.

    Padding rows have a zero normal and a huge offset, so they are never the most violated edge.
    """
    edges = max((len(s.halfplanes[1]) for s in surfaces), default=1)
    origins = np.array([s.origin for s in surfaces]).reshape(-1, 3)
    frames = np.array([s.rotation for s in surfaces]).reshape(-1, 3, 3)
    normals = np.zeros((len(surfaces), edges, 2))
    offsets = np.full((len(surfaces), edges), 1e300)
    for k, s in enumerate(surfaces):
        a, b = s.halfplanes
        normals[k, :len(b)] = a
        offsets[k, :len(b)] = b
    return origins, frames, normals, offsets


__all__ = ["QuasiStatic", "QuasiStaticConfig", "stances_within_reach"]
