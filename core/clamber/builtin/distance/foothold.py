"""Foothold-graph heuristic: Eq. 3.3 with the straight line replaced by a path through footholds.

On terrain where most of the ground cannot hold a foot (tilted quadrilaterals
that cut through one another, Ch. IV §4.6.1), the straight-line distance of
Eq. 3.3 and the box grid of Eq. 6.7 both have plateaus and false minima: a
stance in front of a gap between footholds looks as close to the goal as one
beside the next foothold. This heuristic sees where a foot can stand.

A foothold map samples the ground on an XY grid: a cell holds a foot if, at
its centre and one of the sampled headings, the footprint lies inside some
surface polygon and the foot's link box (as the quasi-static collision check
of Ch. III §3.3 places it) touches no other surface. Footholds within the
transition model's stride R (:meth:`~clamber.interfaces.TransitionModel.stride_max`)
and the robot's step height of each other are linked: a moving foot lands
within R of the standing one, so the footholds a plan visits, in order, form
such a chain. Dijkstra's algorithm from the footholds near the goal gives the
length d_f of the shortest chain from every foothold, and for any point p

    q(p) = min { d_f(c) + |p − c| : c a foothold, |p − c| ≤ R }.

The estimate follows Eq. 3.3 with q in place of the Euclidean foot distance,

    h(s) = Σ_feet [ q(p_i) + w_s q(p_i) / d_max ]  (+ w_palm · number of palm contacts),

where the optional palm term breaks the tie between a stance and the same
stance with palms added or moved (their feet, hence q, are the same).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from clamber.interfaces import Heuristic, StrategyConfig, TransitionModel
from clamber.interfaces.options import option
from clamber.model.collision import CollisionWorld, link_box_pose
from clamber.model.geometry import frame_from_normal_and_heading, rectangle_corners
from clamber.model.geometry import distances_to_convex_polygon
from clamber.model.types import FEET, LEFT_FOOT, Contact, Stance, State


@dataclass
class FootholdGridConfig(StrategyConfig):
    """Options of the foothold map and of the estimate.

    Attributes
    ----------
    resolution
        XY cell size (m) of the foothold map.
    headings_deg
        Foot headings (deg, world frame) tried at each cell; a cell is a
        foothold if one of them fits.
    max_tilt_deg
        Steepest surface (deg) sampled for footholds.
    collision_clearance
        Gap (m) between the footprint and the bottom of the link box, as in
        the quasi-static checker.
    w_step
        The step weight of Eq. 3.2 that the estimate carries (m).
    step_max
        d_max: the longest translation of a foot in one action (m); ``None``
        uses twice the robot's largest foot separation, as Eq. 3.3 does.
    w_palm
        Added per palm contact: a tie-break (m) between stances that differ
        only by their palms (0 disables).
    standable
        Count a cell as a foothold only if one foot alone can stand there
        (its static-equilibrium polygon, :mod:`clamber.physics.statics`, is not
        empty): the standing foot of the next step holds the robot alone.
    dead_end
        Added (m) to a stance from which no foot can be lifted: for every foot
        that may move next (not the one that moved last), the rest of the
        stance has no static-equilibrium polygon within the robot's CoM reach
        of the feet mid-point. Only a palm contact can get such a stance going
        again (0 disables). Tested on the feet alone (a single foot's polygon
        is analytic); a stance with palms is never counted as stuck.
    """

    name: str = "foothold_grid"
    resolution: float = option(0.03, gt=0)
    headings_deg: list[float] = field(default_factory=lambda: [10.0 * k for k in range(-6, 7)])
    max_tilt_deg: float = option(45.0, gt=0, le=90)
    collision_clearance: float = option(0.005, ge=0)
    w_step: float = option(10.0, ge=0)
    step_max: float | None = option(None, gt=0)
    w_palm: float = option(1.0, ge=0)
    standable: bool = True
    dead_end: float = option(20.0, ge=0)


class FootholdGrid(Heuristic):
    """Cost-to-go along chains of footholds (see the module docstring).

    Not admissible (the chain length is not a bound on the Eq. 3.2 cost of
    every plan); its +inf is never returned: a foot with no linked foothold
    within reach gets the largest finite chain length plus its straight-line
    distance, so such states come after every state whose feet see a chain.
    """

    Config = FootholdGridConfig
    admissible = False

    def __init__(self, config: FootholdGridConfig, context) -> None:  # type: ignore[no-untyped-def]
        super().__init__(config, context)
        robot = context.robot
        self.step_max = config.step_max or 2.0 * robot.reach.foot_distance_max
        self.stride = float(robot.reach.foot_distance_max)
        env = context.environment
        ground = [s for s in env.surfaces if s.kind != "wall" and s.tilt <= math.radians(config.max_tilt_deg)]
        points = np.vstack([s.vertices for s in ground]) if ground else np.zeros((1, 3))
        self.origin = points[:, :2].min(axis=0)
        extent = points[:, :2].max(axis=0) - self.origin
        self.shape = (int(math.ceil(extent[0] / config.resolution)) + 1,
                      int(math.ceil(extent[1] / config.resolution)) + 1)
        self.footholds = self._footholds(ground)
        self._value: np.ndarray | None = None
        self._beyond = 0.0

    def bind(self, transitions: TransitionModel) -> None:
        """Link footholds up to the stride bound R of ``transitions`` (the robot's foot separation without one)."""
        stride = transitions.stride_max()
        self.stride = float(stride) if stride is not None else float(self.context.robot.reach.foot_distance_max)
        self._value = None

    def _footholds(self, ground) -> np.ndarray:  # type: ignore[no-untyped-def]
        """Foothold points ``(k, 3)``: cell centres where the footprint fits a surface, link box clear.

        Per surface, every cell centre in its XY bounds is tried at every
        heading as one array operation (footprint in the polygon), then one
        batched collision query; with ``standable``, a (surface, heading) pair
        whose single-foot static-equilibrium polygon is empty is skipped (it
        depends only on the normal, the heading and μ). Where surfaces overlap,
        the highest fitting one at a cell wins.
        """
        config: FootholdGridConfig = self.config  # type: ignore[assignment]
        spec = self.context.robot.end_effectors[LEFT_FOOT]
        corners = rectangle_corners(spec.size)
        world = CollisionWorld(self.context.environment)
        res = config.resolution
        headings = np.radians(np.asarray(config.headings_deg, dtype=float))
        best_z = np.full(self.shape, -np.inf)
        for surface in ground:
            n = surface.normal
            rotations = np.array([frame_from_normal_and_heading(n, float(t)) for t in headings])
            if config.standable:
                keep = [len(self.context.support_polygons(Stance({LEFT_FOOT: Contact(
                    LEFT_FOOT, surface.origin, r, surface.index)}))) >= 3 for r in rotations]
                rotations = rotations[np.array(keep, dtype=bool)]
            if not len(rotations):
                continue
            lo, hi = surface.vertices[:, :2].min(axis=0), surface.vertices[:, :2].max(axis=0)
            i0, j0 = np.maximum(np.floor((lo - self.origin) / res).astype(int), 0)
            i1, j1 = np.minimum(np.floor((hi - self.origin) / res).astype(int), np.array(self.shape) - 1)
            ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
            ii, jj = ii.ravel(), jj.ravel()
            xy = self.origin + (np.column_stack([ii, jj]) + 0.5) * res
            z = surface.origin[2] - ((xy[:, 0] - surface.origin[0]) * n[0] + (xy[:, 1] - surface.origin[1]) * n[1]) / n[2]
            centres = np.column_stack([xy, z])
            local = surface.to_local(centres)[:, :2]
            a, b = surface.halfplanes
            # footprint corners in the surface frame, per heading: (H, 4, 2)
            offsets = np.einsum("ck,hjk,jl->hcl", corners, rotations, surface.rotation)[:, :, :2]
            slack = np.einsum("nhcd,kd->nhck", local[:, None, None, :] + offsets[None], a) - b
            fits = np.all(slack <= 1e-9, axis=(2, 3)) & (z > best_z[ii, jj])[:, None]  # (cells, headings)
            rows, which = np.nonzero(fits)
            if not len(rows):
                continue
            chosen = rotations[which]
            size, boxes = link_box_pose(centres[rows], chosen, spec.link_box, config.collision_clearance)
            clear = ~world.boxes_collide(np.tile(size, (len(rows), 1)), chosen, boxes, np.full(len(rows), surface.index))
            good = np.unique(rows[clear])
            best_z[ii[good], jj[good]] = z[good]
        ok = np.isfinite(best_z)
        ij = np.argwhere(ok)
        xy = self.origin + (ij + 0.5) * res
        return np.column_stack([xy, best_z[ok]])

    def _solve(self) -> np.ndarray:
        """q at every cell centre of the map (+inf where no foothold chain is within reach)."""
        env = self.context.environment
        robot = self.context.robot
        nx, ny = self.shape
        res = self.config.resolution  # type: ignore[attr-defined]
        cells = self.origin + (np.argwhere(np.ones(self.shape, dtype=bool)) + 0.5) * res
        value = np.full(nx * ny, np.inf)
        k = len(self.footholds)
        if k == 0:
            return value.reshape(self.shape)
        xy, z = self.footholds[:, :2], self.footholds[:, 2]
        tree = cKDTree(xy)
        pairs = np.asarray(tree.query_pairs(self.stride, output_type="ndarray"), dtype=int).reshape(-1, 2)
        pairs = pairs[np.abs(z[pairs[:, 0]] - z[pairs[:, 1]]) <= robot.reach.step_height_max]
        # footholds from which a foot is at the goal: within the goal radius plus half a stance of it
        goal = env.goal.position[:2]
        reach_goal = env.goal.radius + 0.5 * robot.reach.foot_distance_max
        to_goal = np.linalg.norm(xy - goal, axis=1)
        sources = np.flatnonzero(to_goal <= reach_goal)
        if not len(sources):
            return value.reshape(self.shape)
        lengths = np.linalg.norm(xy[pairs[:, 0]] - xy[pairs[:, 1]], axis=1)
        # links both ways, and a virtual node k joined to the goal footholds by their distance to the goal
        rows = np.concatenate([pairs[:, 0], pairs[:, 1], np.full(len(sources), k)])
        cols = np.concatenate([pairs[:, 1], pairs[:, 0], sources])
        weights = np.concatenate([lengths, lengths, to_goal[sources]])
        graph = coo_matrix((np.maximum(weights, 1e-9), (rows, cols)), shape=(k + 1, k + 1)).tocsr()
        chain = dijkstra(graph, directed=True, indices=k)[:k]
        reachable = np.isfinite(chain)
        if not reachable.any():
            return value.reshape(self.shape)
        near = cKDTree(xy[reachable]).sparse_distance_matrix(cKDTree(cells), self.stride, output_type="coo_matrix")
        totals = near.data + chain[reachable][near.row]
        np.minimum.at(value, near.col, totals)
        on_grid = np.floor((xy[reachable] - self.origin) / res).astype(int)
        flat = on_grid[:, 0] * ny + on_grid[:, 1]
        np.minimum.at(value, flat, chain[reachable])  # a foothold's own cell: its chain length
        return value.reshape(self.shape)

    @property
    def value(self) -> np.ndarray:
        """q (m) per map cell, +inf where no foothold chain to the goal is within one stride."""
        if self._value is None:
            self._value = self._solve()
            finite = self._value[np.isfinite(self._value)]
            self._beyond = float(finite.max()) if finite.size else 0.0
        return self._value

    def foot_distance(self, xy: np.ndarray) -> np.ndarray:
        """q (m) at points ``(n, 2)``; where it is +inf, the largest finite q plus the distance to the goal."""
        value = self.value
        res = self.config.resolution  # type: ignore[attr-defined]
        ij = np.floor((np.asarray(xy, dtype=float) - self.origin) / res).astype(int)
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < self.shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < self.shape[1])
        q = np.full(len(ij), np.inf)
        q[inside] = value[ij[inside, 0], ij[inside, 1]]
        lost = ~np.isfinite(q)
        if lost.any():
            goal = self.context.environment.goal.position[:2]
            q[lost] = self._beyond + np.linalg.norm(np.asarray(xy)[lost] - goal, axis=1)
        return q

    def stuck(self, state: State) -> bool:
        """Whether no foot that may move next can be lifted (see ``dead_end``)."""
        stance = state.stance
        midpoint = stance.feet_midpoint[:2].reshape(1, 2)
        reach = self.context.robot.reach.com_offset_max
        for foot in FEET:
            if foot == state.last_moved:
                continue
            other = FEET[1] if foot == FEET[0] else FEET[0]
            polygon = self.context.support_polygons(Stance({other: stance[other]}))
            if len(polygon) >= 3 and float(distances_to_convex_polygon(midpoint, polygon)[0]) <= reach:
                return False
        # palms may hold what one foot cannot: unknown without their (costly) polygon, so not counted
        return len(stance) == len(FEET)

    def estimate(self, states: Sequence[State]) -> np.ndarray:
        config: FootholdGridConfig = self.config  # type: ignore[assignment]
        environment = self.context.environment
        if not states:
            return np.zeros(0)
        feet = np.array([[s.stance[f].position[:2] for f in FEET] for s in states]).reshape(-1, 2)
        q = self.foot_distance(feet).reshape(len(states), 2)
        h = np.sum(q + config.w_step * q / self.step_max, axis=1)
        if config.w_palm > 0.0:
            h += config.w_palm * np.array([len(s.stance) - len(FEET) for s in states])
        if config.dead_end > 0.0:
            h += config.dead_end * np.array([self.stuck(s) for s in states])
        done = np.array([environment.reached_goal(s.stance) for s in states])
        return np.where(done, 0.0, h)
