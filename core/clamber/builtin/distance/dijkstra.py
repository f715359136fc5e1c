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

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from clamber.model.collision import CollisionWorld
from clamber.interfaces import Heuristic, StrategyConfig
from clamber.model.types import State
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


class DijkstraGrid(Heuristic):
    """Eq. 6.7: cost-to-go of a floating box on a collision-pruned SE(2) grid."""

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
        self.distance = self._solve(CollisionWorld(env))

    def _cell_height(self, x: float, y: float) -> float | None:
        index = self.context.environment.index
        r = self.config.resolution / 2.0  # type: ignore[attr-defined]
        heights = [h.distance for dx, dy in ((0, 0), (r, r), (r, -r), (-r, r), (-r, -r))
                   for h in index.project_down(x + dx, y + dy)[:1]]
        return max(heights) if heights else None

    def _solve(self, world: CollisionWorld) -> np.ndarray:
        config: DijkstraGridConfig = self.config  # type: ignore[assignment]
        nx, ny, nt = self.shape
        free = np.zeros(self.shape, dtype=bool)
        box = np.array(config.box, dtype=float)
        for i in range(nx):
            for j in range(ny):
                x, y = self.origin + (np.array([i, j]) + 0.5) * config.resolution
                z = self._cell_height(float(x), float(y))
                if z is None:
                    continue
                center_z = z + config.box_clearance + box[2] / 2.0
                for k in range(nt):
                    theta = 2.0 * math.pi * k / nt
                    c, s = math.cos(theta), math.sin(theta)
                    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
                    free[i, j, k] = not world.box_collides(box, rotation, np.array([x, y, center_z]))
        index = np.arange(free.size).reshape(self.shape)
        rows, cols, weights = [], [], []
        moves = [(di, dj, 0, config.resolution * math.hypot(di, dj))
                 for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]
        turn = config.turn_cost * 2.0 * math.pi / nt
        if nt > 1:
            moves += [(0, 0, 1, turn), (0, 0, -1, turn)]
        for di, dj, dk, w in moves:
            src = free[max(0, -di):nx - max(0, di), max(0, -dj):ny - max(0, dj), :]
            dst_slice = (slice(max(0, di), nx + min(0, di)), slice(max(0, dj), ny + min(0, dj)))
            dst = np.roll(free, -dk, axis=2)[dst_slice]
            ok = src & dst
            a = index[max(0, -di):nx - max(0, di), max(0, -dj):ny - max(0, dj), :][ok]
            b = np.roll(index, -dk, axis=2)[dst_slice][ok]
            rows.append(a)
            cols.append(b)
            weights.append(np.full(len(a), max(w, 1e-9)))
        graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                           shape=(free.size, free.size)).tocsr()
        gi, gj = self._cell(self.context.environment.goal.position[:2])
        goal_cells = [index[gi, gj, k] for k in range(nt) if free[gi, gj, k]]
        if not goal_cells:
            return np.full(self.shape, np.inf)
        # Dijkstra from the goal over reversed edges (the grid is symmetric)
        dist = dijkstra(graph.T, directed=True, indices=goal_cells, min_only=True)
        return dist.reshape(self.shape)

    def _cell(self, xy: np.ndarray) -> tuple[int, int]:
        ij = np.floor((np.asarray(xy) - self.origin) / self.config.resolution).astype(int)  # type: ignore[attr-defined]
        return (int(np.clip(ij[0], 0, self.shape[0] - 1)), int(np.clip(ij[1], 0, self.shape[1] - 1)))

    def _lookup(self, xy: np.ndarray, heading: float) -> float:
        i, j = self._cell(xy)
        nt = self.shape[2]
        k = int(round(heading / (2.0 * math.pi / nt))) % nt
        value = self.distance[i, j, k]
        if np.isfinite(value):
            return float(value)
        # feet can stand where the box's cell is pruned (edge of a surface): nearest free neighbour
        window = self.distance[max(0, i - 1):i + 2, max(0, j - 1):j + 2, :]
        best = float(np.min(window))
        return best + self.config.resolution if np.isfinite(best) else math.inf  # type: ignore[attr-defined]

    def estimate(self, states: Sequence[State]) -> np.ndarray:
        config: DijkstraGridConfig = self.config  # type: ignore[assignment]
        goal = self.context.environment
        out = np.empty(len(states))
        for n, state in enumerate(states):
            stance = state.stance
            if goal.reached_goal(stance):
                out[n] = 0.0
                continue
            d = self._lookup(stance.feet_midpoint[:2], stance.heading)
            out[n] = config.w_xy * d + config.w_step * d / self.step_max
        return out
