"""The torso pose guiding path: A* over SE(2) × M (Ch. V §5.4, Eqs. 5.1–5.4, Fig. 5.3).

The torso pose grid discretises ``(x, y)`` at ``resolution`` (0.15 m; the
released code 0.135 m) and θ at ``angle`` (30°); each cell carries the contact
mode ``m`` ∈ M = {feet, feet + left palm, feet + right palm, all} of the action
that reached it (Eq. 5.2). From a cell at heading θ the torso moves to the
cells inside its torso window (the inner quarter of the foot-transition
ellipse turned to θ) and turns by at most one heading bin (as the released
code does), the move being inside the windows of both headings. The edge
cost (Eq. 5.3) is

    Δg_tp = l + w_s + w_tr Δg_tr(p_i, p_j, m_j) + w_m [m_i ≠ m_j],
    Δg_tr = exp(−|Γ+|_pred(v, m_j)),

``l`` the XY length of the move and ``v`` the model direction nearest the move
in the torso frame of ``p_i``; the heuristic (Eq. 5.4) is
``h = d + w_s d / d_t,max`` (``d`` the XY distance to the goal, ``d_t,max``
the longest move). Defaults w_s = 3, w_m = 2, w_tr = 10.

A cell is valid when its window has a feasible start foot combination
(|Γ| > 0, Eq. 5.5); a palm mode is allowed on an edge only when the mode's
palms reach a surface from both cells (released code). The model is called
once, for every window of the map; the A* expands one cell at a time with
its successors' costs evaluated as arrays.
"""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from clamber.interfaces.segmenter import CONTACT_MODES, GuidingPath
from clamber.interfaces.traversability_model import TraversabilityModel
from clamber.model.types import Environment
from clamber_traversability.contact_points import FOOT_KINDS
from clamber_traversability.features import FeatureSettings, window_features
from clamber_traversability.step_model import window_moves


@dataclass(frozen=True)
class GuidingPathSettings:
    """Eq. 5.3–5.4 weights and the torso grid (the text's values as defaults)."""

    w_s: float = 3.0
    w_m: float = 2.0
    w_tr: float = 10.0
    resolution: float = 0.15
    angle_deg: float = 30.0
    max_expansions: int = 500_000


@dataclass(frozen=True)
class TorsoGrid:
    """Cells ``(i, j, k)`` at ``lower + (i, j) · resolution`` and heading ``k · angle`` (window ``(i ny + j) K + k``)."""

    lower: np.ndarray
    shape: tuple[int, int]
    resolution: float
    headings: np.ndarray

    @staticmethod
    def of(environment: Environment, resolution: float, angle: float) -> "TorsoGrid":
        """The grid over the XY extent of the environment's foot surfaces."""
        feet = [s for s in environment.surfaces if s.kind in FOOT_KINDS and s.normal[2] > 1e-6] \
            or list(environment.surfaces)
        lo = np.min([s.vertices[:, :2].min(axis=0) for s in feet], axis=0)
        hi = np.max([s.vertices[:, :2].max(axis=0) for s in feet], axis=0)
        lower = np.floor(lo / resolution) * resolution
        shape = tuple(int(v) for v in np.floor((hi - lower) / resolution + 1e-9).astype(int) + 1)
        count = int(round(2 * math.pi / angle))
        return TorsoGrid(lower, shape, float(resolution), np.arange(count) * (2 * math.pi / count))

    def windows(self) -> np.ndarray:
        """``(nx ny K, 3)`` every cell's torso pose, in window order."""
        i, j, k = np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]), np.arange(len(self.headings)),
                              indexing="ij")
        return np.column_stack([self.lower[0] + i.ravel() * self.resolution,
                                self.lower[1] + j.ravel() * self.resolution, self.headings[k.ravel()]])

    def cell(self, x: float, y: float, theta: float) -> tuple[int, int, int]:
        """The cell nearest a torso pose (clipped to the grid)."""
        i = int(np.clip(round((x - self.lower[0]) / self.resolution), 0, self.shape[0] - 1))
        j = int(np.clip(round((y - self.lower[1]) / self.resolution), 0, self.shape[1] - 1))
        k = int(round(theta / (2 * math.pi / len(self.headings)))) % len(self.headings)
        return i, j, k


class GuidingPathPlanner:
    """Eqs. 5.3–5.4 on one environment: the model's predictions for the whole map, then A* queries."""

    def __init__(self, environment: Environment, model: TraversabilityModel,
                 settings: GuidingPathSettings | None = None, features: FeatureSettings | None = None) -> None:
        self.environment = environment
        self.settings = settings = settings or GuidingPathSettings()
        self.grid = grid = TorsoGrid.of(environment, settings.resolution, math.radians(settings.angle_deg))
        windows = grid.windows()
        _, window = window_features(environment, windows, features)
        self.valid = window.combinations > 0
        self.allowed = window.mode_allowed()
        self.cost = np.exp(-np.asarray(model.predict(environment, windows), dtype=float))   # Δg_tr (N, D, M)
        self._moves = self._successors(np.asarray(model.directions, dtype=float)[:, :2])

    def _successors(self, directions: np.ndarray) -> list[tuple[np.ndarray, ...]]:
        """Per heading: the moves ``(di, dj, k', direction index, length)`` of Fig. 5.3 with ≤ 1 bin of turn."""
        grid, count = self.grid, len(self.grid.headings)
        windows = [{tuple(o) for o in window_moves(grid.resolution, h).tolist()} for h in grid.headings]
        out = []
        for k, heading in enumerate(grid.headings):
            rows = []
            for turn in (-1, 0, 1):
                target = (k + turn) % count
                for di, dj in sorted(windows[k] & windows[target]):
                    world = np.array([di, dj]) * grid.resolution
                    c, s = math.cos(heading), math.sin(heading)
                    local = np.array([c * world[0] + s * world[1], -s * world[0] + c * world[1]])
                    nearest = int(np.argmin(np.linalg.norm(directions - local, axis=1)))
                    rows.append((di, dj, target, nearest, float(np.hypot(*world))))
            table = np.array(rows, dtype=float)
            out.append((table[:, 0].astype(np.intp), table[:, 1].astype(np.intp), table[:, 2].astype(np.intp),
                        table[:, 3].astype(np.intp), table[:, 4]))
        return out

    def plan(self, start: tuple[float, float, float], goal: tuple[float, float]) -> GuidingPath | None:
        """The Eq. 5.3-optimal path from the start pose to the goal cell (any heading, any mode); None if none."""
        settings, grid = self.settings, self.grid
        modes, count = len(CONTACT_MODES), len(grid.headings)
        ny = grid.shape[1]
        longest = max(float(m[4].max()) for m in self._moves)
        goal_xy = np.asarray(goal, dtype=float)
        gi, gj, _ = grid.cell(goal_xy[0], goal_xy[1], 0.0)
        si, sj, sk = grid.cell(*start)
        first = (si * ny + sj) * count + sk
        if not self.valid[first]:
            return None
        size = self.valid.size * modes
        g = np.full(size, np.inf)
        parent = np.full(size, -1, dtype=np.intp)
        closed = np.zeros(size, dtype=bool)
        heap: list[tuple[float, int]] = []

        def heuristic(i: int, j: int) -> float:
            d = math.hypot(grid.lower[0] + i * grid.resolution - goal_xy[0], grid.lower[1] + j * grid.resolution - goal_xy[1])
            return d + settings.w_s * d / longest

        for m in np.flatnonzero(self.allowed[first]).tolist():
            g[first * modes + m] = 0.0
            heapq.heappush(heap, (heuristic(si, sj), first * modes + m))
        mode_range = np.arange(modes)
        expansions = 0
        while heap and expansions < settings.max_expansions:
            _, state = heapq.heappop(heap)
            if closed[state]:
                continue
            closed[state] = True
            window, mode = divmod(state, modes)
            cell, k = divmod(window, count)
            i, j = divmod(cell, ny)
            if (i, j) == (gi, gj):
                return self._path(state, parent)
            expansions += 1
            di, dj, target, direction, length = self._moves[k]
            ni, nj = i + di, j + dj
            inside = (ni >= 0) & (ni < grid.shape[0]) & (nj >= 0) & (nj < ny)
            ni, nj, target, direction, length = ni[inside], nj[inside], target[inside], direction[inside], length[inside]
            successor = (ni * ny + nj) * count + target
            keep = self.valid[successor]
            successor, direction, length = successor[keep], direction[keep], length[keep]
            step = (length + settings.w_s)[:, None] + settings.w_tr * self.cost[window, direction, :] \
                + settings.w_m * (mode_range != mode)[None, :]
            allowed = self.allowed[window][None, :] & self.allowed[successor]
            states = successor[:, None] * modes + mode_range[None, :]
            total = g[state] + step
            better = allowed & (total < g[states]) & ~closed[states]
            for s, value in zip(states[better].tolist(), total[better].tolist()):
                g[s] = value
                parent[s] = state
                si_, sj_ = divmod(s // modes // count, ny)
                heapq.heappush(heap, (value + heuristic(si_, sj_), s))
        return None

    def _path(self, state: int, parent: np.ndarray) -> GuidingPath:
        """The path ending in ``state``, with each edge's mode and Δg_tr."""
        modes, count, grid = len(CONTACT_MODES), len(self.grid.headings), self.grid
        chain = [state]
        while parent[chain[-1]] >= 0:
            chain.append(int(parent[chain[-1]]))
        chain.reverse()
        windows = np.array([s // modes for s in chain])
        edge_modes = np.array([s % modes for s in chain[1:]], dtype=int)
        cells, headings = np.divmod(windows, count)
        i, j = np.divmod(cells, grid.shape[1])
        poses = np.column_stack([grid.lower[0] + i * grid.resolution, grid.lower[1] + j * grid.resolution,
                                 grid.headings[headings]])
        costs = []
        for a, b, m in zip(windows[:-1], windows[1:], edge_modes):
            (ia, ja), (ib, jb) = np.divmod(a // count, grid.shape[1]), np.divmod(b // count, grid.shape[1])
            moves = self._moves[a % count]
            row = np.flatnonzero((moves[0] == ib - ia) & (moves[1] == jb - ja) & (moves[2] == b % count))[0]
            costs.append(self.cost[a, moves[3][row], m])
        return GuidingPath(poses, edge_modes, np.array(costs, dtype=float))
