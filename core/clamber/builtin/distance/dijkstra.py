"""SE(2)-grid Dijkstra heuristic of Eq. 6.7 (and 7.8).

A floating box (the simplified robot of Fig. 6.3) moves on an SE(2) grid over
the environment. Cells with no walking surface beneath, or where the box at
that heading collides with the environment, are pruned. Dijkstra's algorithm
from the goal cell over the 8-connected grid (plus in-place turns) gives
d_Dijkstra for every cell; the heuristic is

    h(s) = w_xy d_Dijkstra(s) + w_s d_Dijkstra(s) / Δd_max        (Eq. 6.7)

queried at the feet mid-point and mean feet heading.
"""
from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
import shapely

from clamber.model.collision import CollisionWorld
from clamber.interfaces import Heuristic, StrategyConfig, TransitionModel
from clamber.model.types import FEET, State
from clamber.interfaces.options import option


@dataclass
class DijkstraGridConfig(StrategyConfig):
    """Options of the SE(2) grid.

    Attributes
    ----------
    resolution
        XY cell size (m) (0.15 m in Ch. V §5.11).
    heading_bins
        Number of heading cells (12 = 30°, Ch. V §5.11).
    box
        Floating box size ``[depth, width, height]`` (m): the torso and arms of
        the robot, which must pass between walls.
    box_clearance
        Height (m) of the box bottom above the walking surface (legs below it
        step over rubble).
    w_xy, w_step
        Weights of Eq. 6.7; the defaults match the Eq. 3.2 edge cost
        (1 per metre, w_s = 10 per step).
    step_max
        Δd_max: an overestimate (m) of how far the feet mid-point moves in one
        transition; ``None`` uses the robot's largest foot separation.
    turn_cost
        Cost (m per rad) of an in-place turn on the grid.
    """

    name: str = "dijkstra_grid"
    resolution: float = option(0.15, gt=0)
    heading_bins: int = option(12, ge=1)
    box: list[float] = option([0.3, 0.5, 1.0], gt=0)
    box_clearance: float = option(0.5, ge=0)
    w_xy: float = option(1.0, ge=0)
    w_step: float = option(10.0, ge=0)
    step_max: float | None = option(None, gt=0)
    turn_cost: float = option(0.0, ge=0)


#: Free and hole cells of the environments seen last, by :meth:`DijkstraGrid._cells_key` (read-only arrays).
_CELLS: "OrderedDict[tuple[object, ...], tuple[np.ndarray, np.ndarray]]" = OrderedDict()
_CELLS_KEPT = 4
#: Sample points or boxes per batched query of :meth:`DijkstraGrid._cells` (bounds the broad phase's arrays).
_CHUNK = 2048


class DijkstraGrid(Heuristic):
    """Eq. 6.7: cost-to-go of a floating box on a collision-pruned SE(2) grid.

    Bound to a transition model that declares
    :meth:`~clamber.interfaces.TransitionModel.stride_max` (``R``), it also

    * joins free cells up to ``R`` apart across cells with no walking surface
      beneath (a gap or the space between stepping stones that one step
      crosses), so the grid plans across what the robot can step over; and
    * declares ``sound_infinity``: it returns +inf only with a proof. Surfaces
      whose XY convex hulls lie within ``R`` of each other form components; a
      moved foot lands within ``R`` of the standing foot, so the feet never
      leave the components of the surfaces they stand on. The goal needs the
      feet mid-point within the goal radius r, so some foot within
      r + max(R, current feet distance)/2 of the goal (XY). No such surface in
      the feet's components: +inf. Elsewhere, where the box's grid has no
      path (a narrow passage the box of Fig. 6.3 does not fit), the value is
      finite: the largest finite grid distance plus the straight-line
      distance, so those states come after every state the grid reaches.

    Unbound (or for a model without ``stride_max``), it has no jump edges and
    its +inf is the grid's unproven word (``sound_infinity`` is False).
    """

    Config = DijkstraGridConfig
    admissible = False

    def __init__(self, config: DijkstraGridConfig, context) -> None:  # type: ignore[no-untyped-def]
        super().__init__(config, context)
        if config.resolution <= 0 or config.heading_bins < 1:
            from clamber.errors import InputError

            raise InputError("heuristic.resolution must be > 0 and heading_bins >= 1")
        env = context.environment
        self.step_max = config.step_max or context.robot.reach.foot_distance_max
        points = np.vstack([s.vertices for s in env.surfaces])
        self.origin = points[:, :2].min(axis=0)
        extent = points[:, :2].max(axis=0) - self.origin
        self.shape = (int(math.ceil(extent[0] / config.resolution)) + 1,
                      int(math.ceil(extent[1] / config.resolution)) + 1, config.heading_bins)
        key = self._cells_key()
        cells = _CELLS.get(key)
        if cells is None:
            cells = _CELLS[key] = self._cells(CollisionWorld(env))
            cells[0].flags.writeable = cells[1].flags.writeable = False
            while len(_CELLS) > _CELLS_KEPT:
                _CELLS.popitem(last=False)
        else:
            _CELLS.move_to_end(key)
        self.free, self.hole = cells
        self.stride: float | None = None
        self._distance: np.ndarray | None = None
        self._beyond = 0.0  # the largest finite grid distance (set with the grid)
        self._reach: SurfaceReach | None = None

    @property
    def sound_infinity(self) -> bool:  # type: ignore[override]
        return self._reach is not None

    def bind(self, transitions: TransitionModel) -> None:
        """Read the stride bound R of ``transitions``; the grid is solved on first use."""
        stride = transitions.stride_max()
        self.stride = None if stride is None else float(stride)
        self._reach = None if self.stride is None else SurfaceReach(self.context.environment, self.stride)
        self._distance = None

    @property
    def distance(self) -> np.ndarray:
        """d_Dijkstra (m) per SE(2) cell, +inf where the box's grid has no path to the goal."""
        if self._distance is None:
            self._distance = self._solve()
            finite = self._distance[np.isfinite(self._distance)]
            self._beyond = float(finite.max()) if finite.size else 0.0
        return self._distance

    def _cells_key(self) -> tuple[object, ...]:
        """What the free and hole cells depend on: the surfaces, the box obstacles and the grid's options.

        Not the goal nor the start: the planners that plan one environment towards several goals (the
        segments of ``planner=segmented``, each with its own goal region) share one computation of the cells.
        """
        env, config = self.context.environment, self.config
        digest = hashlib.sha1()
        for surface in env.surfaces:
            digest.update(np.ascontiguousarray(surface.vertices, dtype=float).tobytes())
            digest.update(str(surface.kind).encode())
        for box in env.obstacles:
            for part in (box.size, box.rotation, box.center):
                digest.update(np.ascontiguousarray(part, dtype=float).tobytes())
        return (digest.hexdigest(), tuple(self.origin), self.shape, config.resolution,  # type: ignore[attr-defined]
                tuple(config.box), config.box_clearance)  # type: ignore[attr-defined]

    def _cells(self, world: CollisionWorld) -> tuple[np.ndarray, np.ndarray]:
        """Free SE(2) cells (surface beneath, box clear) and XY hole cells (no surface beneath).

        A cell's height is the highest walking surface under its centre and its four half-cell corners; the
        box of Fig. 6.3 stands ``box_clearance`` above it at each heading. Both are batched: one vertical
        projection of every sample point and one box query per chunk of cells and headings.
        """
        config: DijkstraGridConfig = self.config  # type: ignore[assignment]
        nx, ny, nt = self.shape
        r = config.resolution
        i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        centres = self.origin + (np.column_stack([i.ravel(), j.ravel()]) + 0.5) * r
        corners = np.array([(0.0, 0.0), (r / 2, r / 2), (r / 2, -r / 2), (-r / 2, r / 2), (-r / 2, -r / 2)])
        samples = (centres[:, None, :] + corners[None]).reshape(-1, 2)
        heights = np.full(len(samples), -np.inf)
        index = self.context.environment.index
        for begin in range(0, len(samples), _CHUNK):
            found, z = index.project_down_batch(samples[begin:begin + _CHUNK], 0.0, np.inf)
            heights[begin:begin + _CHUNK] = np.where(found >= 0, z, -np.inf)
        top = heights.reshape(-1, len(corners)).max(axis=1)
        hole = ~np.isfinite(top).reshape(nx, ny)
        box = np.array(config.box, dtype=float)
        ground = np.flatnonzero(np.isfinite(top))
        angles = 2.0 * math.pi * np.arange(nt) / nt
        c, s = np.cos(angles), np.sin(angles)
        turns = np.zeros((nt, 3, 3))
        turns[:, 0, 0], turns[:, 0, 1], turns[:, 1, 0], turns[:, 1, 1], turns[:, 2, 2] = c, -s, s, c, 1.0
        cell, heading = np.repeat(ground, nt), np.tile(np.arange(nt), len(ground))
        boxes = np.column_stack([centres[cell], top[cell] + config.box_clearance + box[2] / 2.0])
        free = np.zeros(nx * ny * nt, dtype=bool)
        for begin in range(0, len(cell), _CHUNK):
            part = slice(begin, begin + _CHUNK)
            count = len(cell[part])
            clear = ~world.boxes_collide(np.broadcast_to(box, (count, 3)), turns[heading[part]], boxes[part])
            free[cell[part] * nt + heading[part]] = clear
        return free.reshape(nx, ny, nt), hole

    def _moves(self) -> list[tuple[int, int, int, float, list[tuple[int, int]]]]:
        """Grid moves (di, dj, dk, length, cells crossed): 8 neighbours, turns, and jumps up to the stride."""
        config: DijkstraGridConfig = self.config  # type: ignore[assignment]
        nt = self.shape[2]
        moves = [(di, dj, 0, config.resolution * math.hypot(di, dj), [])
                 for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]
        if nt > 1:
            turn = config.turn_cost * 2.0 * math.pi / nt
            moves += [(0, 0, 1, turn, []), (0, 0, -1, turn, [])]
        reach = 0 if self.stride is None else int(self.stride / config.resolution)
        for di in range(-reach, reach + 1):
            for dj in range(-reach, reach + 1):
                if max(abs(di), abs(dj)) <= 1 or config.resolution * math.hypot(di, dj) > self.stride:  # type: ignore[operator]
                    continue
                samples = 4 * max(abs(di), abs(dj))
                crossed = {(round(di * t / samples), round(dj * t / samples)) for t in range(1, samples)}
                crossed -= {(0, 0), (di, dj)}
                moves.append((di, dj, 0, config.resolution * math.hypot(di, dj), sorted(crossed)))
        return moves

    def _solve(self) -> np.ndarray:
        nx, ny, nt = self.shape
        free, hole = self.free, self.hole
        index = np.arange(free.size).reshape(self.shape)
        rows, cols, weights = [], [], []

        for di, dj, dk, w, crossed in self._moves():
            window = shifted_slices(0, 0, nx, ny, di, dj)
            src = free[window]
            dst = np.roll(free, -dk, axis=2)[shifted_slices(di, dj, nx, ny)]
            ok = src & dst
            if crossed:  # a jump: only over holes (or free cells), and over at least one hole
                over_hole = np.zeros(ok.shape[:2], dtype=bool)
                for ci, cj in crossed:
                    cell = shifted_slices(ci, cj, nx, ny, di, dj)
                    ok &= hole[cell][..., None] | free[cell]
                    over_hole |= hole[cell]
                ok &= over_hole[..., None]
            a = index[window][ok]
            b = np.roll(index, -dk, axis=2)[shifted_slices(di, dj, nx, ny)][ok]
            rows.append(a)
            cols.append(b)
            weights.append(np.full(len(a), max(w, 1e-9)))
        graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                           shape=(free.size, free.size)).tocsr()
        gi, gj = self._cell(self.context.environment.goal.position[:2])
        goal_cells = [index[gi, gj, k] for k in range(nt) if free[gi, gj, k]]
        if not goal_cells:
            return np.full(self.shape, np.inf)
        # Dijkstra from the goal over reversed edges
        dist = dijkstra(graph.T, directed=True, indices=goal_cells, min_only=True)
        return dist.reshape(self.shape)

    def _cell(self, xy: np.ndarray) -> tuple[int, int]:
        ij = np.floor((np.asarray(xy) - self.origin) / self.config.resolution).astype(int)  # type: ignore[attr-defined]
        return (int(np.clip(ij[0], 0, self.shape[0] - 1)), int(np.clip(ij[1], 0, self.shape[1] - 1)))

    def grid_distance(self, xy: np.ndarray, heading: float) -> float:
        """d_Dijkstra (m) at a feet mid-point and heading, +inf where the grid has no path."""
        i, j = self._cell(xy)
        nt = self.shape[2]
        k = int(round(heading / (2.0 * math.pi / nt))) % nt
        value = self.distance[i, j, k]
        if np.isfinite(value):
            return float(value)
        # feet can stand where the box's cell is pruned (edge of a surface), and the mid-point of
        # feet astride a gap lies over it: nearest free cell within one cell, or within half a
        # stride over a hole, plus the distance to it
        res = self.config.resolution  # type: ignore[attr-defined]
        if self.stride is None or not self.hole[i, j]:
            best = float(np.min(self.distance[max(0, i - 1):i + 2, max(0, j - 1):j + 2, :])) + res
            return best if np.isfinite(best) else math.inf
        r = max(1, int(math.ceil(self.stride / 2.0 / res)))
        i0, j0 = max(0, i - r), max(0, j - r)
        window = self.distance[i0:i + r + 1, j0:j + r + 1, :].min(axis=2)
        di, dj = np.meshgrid(np.arange(i0, i0 + window.shape[0]) - i, np.arange(j0, j0 + window.shape[1]) - j,
                             indexing="ij")
        best = float(np.min(window + res * np.hypot(di, dj)))
        return best if np.isfinite(best) else math.inf

    def estimate(self, states: Sequence[State]) -> np.ndarray:
        config: DijkstraGridConfig = self.config  # type: ignore[assignment]
        environment = self.context.environment
        out = np.empty(len(states))
        self.distance  # solve the grid (and its largest finite distance) on first use
        beyond = self._beyond
        for n, state in enumerate(states):
            stance = state.stance
            if environment.reached_goal(stance):
                out[n] = 0.0
                continue
            d = self.grid_distance(stance.feet_midpoint[:2], stance.heading)
            if math.isinf(d) and self._reach is not None:
                if not self._reach.may_reach_goal(stance):
                    out[n] = math.inf  # proven: no foot can get near the goal
                    continue
                d = beyond + float(np.linalg.norm(stance.feet_midpoint[:2] - environment.goal.position[:2]))
            out[n] = config.w_xy * d + config.w_step * d / self.step_max
        return out


def shifted_slices(di: int, dj: int, nx: int, ny: int, wi: int | None = None,
                   wj: int | None = None) -> tuple[slice, slice]:
    """Slices of the cells (i + di, j + dj) for the sources (i, j) of a move of (wi, wj) (default (di, dj))."""
    wi = di if wi is None else wi
    wj = dj if wj is None else wj
    i0, j0 = max(0, -wi), max(0, -wj)
    return (slice(i0 + di, nx - max(0, wi) + di), slice(j0 + dj, ny - max(0, wj) + dj))


class SurfaceReach:
    """Which surfaces the feet can ever stand on, given a stride bound R (the proof of +inf).

    Surfaces are joined when their XY convex hulls are within R; a foot only
    lands within R of the standing foot, so it stays in the components of the
    surfaces the feet stand on now.
    """

    def __init__(self, environment, stride: float) -> None:  # type: ignore[no-untyped-def]
        hulls = [shapely.MultiPoint(np.asarray(s.vertices)[:, :2]).convex_hull for s in environment.surfaces]
        n = len(hulls)
        near = np.zeros((n, n), dtype=bool)
        for a in range(n):
            for b in range(a, n):
                near[a, b] = near[b, a] = hulls[a].distance(hulls[b]) <= stride + 1e-9
        self.count, self.label = connected_components(near, directed=False)
        goal = shapely.Point(environment.goal.position[:2])
        gap = np.array([hull.distance(goal) for hull in hulls])
        self.goal_gap = np.array([gap[self.label == c].min() for c in range(self.count)])
        self.hulls, self.stride, self.radius = hulls, stride, float(environment.goal.radius)

    def components(self, contact) -> set[int]:  # type: ignore[no-untyped-def]
        """Components of the surface of ``contact`` (or of every surface under its XY, if unknown)."""
        if 0 <= contact.surface < len(self.label):
            return {int(self.label[contact.surface])}
        point = shapely.Point(contact.position[:2])
        return {int(self.label[i]) for i, hull in enumerate(self.hulls) if hull.distance(point) <= 1e-6}

    def may_reach_goal(self, stance) -> bool:  # type: ignore[no-untyped-def]
        """False only if no foot can ever get within r + max(R, feet distance)/2 of the goal (XY)."""
        feet = [stance[f] for f in FEET]
        separation = float(np.linalg.norm(feet[0].position[:2] - feet[1].position[:2]))
        slack = self.radius + 0.5 * max(self.stride, separation) + 1e-9
        components = set().union(*(self.components(c) for c in feet))
        return any(self.goal_gap[c] <= slack for c in components)
