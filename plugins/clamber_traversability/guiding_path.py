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
    Δg_tr = exp(−``|Γ+|_pred``(v, m_j)),

``l`` the XY length of the move and ``v`` the model direction nearest the move
in the torso frame of ``p_i``; the heuristic (Eq. 5.4) is
``h = d + w_s d / d_t,max`` (``d`` the XY distance to the goal, ``d_t,max``
the longest move). Defaults w_s = 3, w_m = 2, w_tr = 10.

A cell is valid when its window has a feasible start foot combination
(``|Γ|`` > 0, Eq. 5.5); a palm mode is allowed on an edge only when the mode's
palms reach a surface from both cells (released code). The model is called
once, for every window of the map; the A* expands one cell at a time with
its successors' costs evaluated as arrays.
"""
from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from clamber.interfaces.segmenter import CONTACT_MODES, GuidingPath
from clamber.interfaces.traversability_model import TraversabilityModel
from clamber.model.types import Environment
from clamber_traversability.contact_points import FOOT_KINDS
from clamber_traversability.features import FeatureSettings, FeaturesStopped, window_features
from clamber_traversability.step_model import window_moves


@dataclass(frozen=True)
class GuidingPathSettings:
    """Eq. 5.3–5.4 weights and the torso grid (the text's values as defaults).

    ``search``: ``astar`` (Eq. 5.4's heuristic, the text) or ``dijkstra``
    (scipy's compiled Dijkstra over the explicit graph; the same optimum, the
    cost-to-go of every state as a by-product, as Eq. 5.10's torso policy
    needs).
    """

    w_s: float = 3.0
    w_m: float = 2.0
    w_tr: float = 10.0
    resolution: float = 0.15
    angle_deg: float = 30.0
    search: str = "astar"
    max_expansions: int = 2_000_000


@dataclass(frozen=True)
class TorsoGrid:
    """Cells ``(i, j, k)`` at ``lower + (i, j) · resolution``, heading ``k · angle``; window ``(i ny + j) K + k``."""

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


class GuidingPathStopped(Exception):
    """The ``deadline`` of :class:`GuidingPathPlanner` passed: between two chunks of the features' windows or
    between two of its stages (features, predictions)."""


class GuidingPathPlanner:
    """Eqs. 5.3–5.4 on one environment: the model's predictions for the whole map, the edge table, then queries.

    Every edge cost except the mode change is tabulated once for the whole
    map: ``successor`` ``(N, S)`` (−1: none) and ``step`` ``(N, S, M)`` =
    ``l + w_s + w_tr Δg_tr`` (+inf where the target is invalid or the mode's
    palms do not reach from both cells), ``N`` the windows in
    :meth:`TorsoGrid.windows` order, ``S`` the most moves of any heading.
    """

    def __init__(self, environment: Environment, model: TraversabilityModel,
                 settings: GuidingPathSettings | None = None, features: FeatureSettings | None = None,
                 deadline: float | None = None) -> None:
        def check(stage: str) -> None:
            if deadline is not None and time.monotonic() >= deadline:
                raise GuidingPathStopped(f"time limit reached after the guiding path's {stage}")

        self.environment = environment
        self.settings = settings = settings or GuidingPathSettings()
        self.grid = grid = TorsoGrid.of(environment, settings.resolution, math.radians(settings.angle_deg))
        windows = grid.windows()
        if features is None:   # the plugin's models name the feature geometry they read: compute it once
            own = getattr(model, "settings", None)
            features = own() if callable(own) else None
        try:
            _, window = window_features(environment, windows, features, deadline)
        except FeaturesStopped as stop:
            raise GuidingPathStopped(f"{stop} of the guiding path's features") from stop
        check("features")
        self.valid = window.combinations > 0
        self.allowed = window.mode_allowed()
        self.cost = np.exp(-np.asarray(model.predict(environment, windows), dtype=float))   # Δg_tr (N, D, M)
        check("predictions")
        self._moves = self._moves_per_heading(np.asarray(model.directions, dtype=float)[:, :2])
        self.longest = max(float(m[4].max()) for m in self._moves)
        self.successor, self.direction, self.step = self._edge_table()

    def _moves_per_heading(self, directions: np.ndarray) -> list[tuple[np.ndarray, ...]]:
        """Per heading: the moves ``(di, dj, k', direction index, length)`` of Fig. 5.3 with ≤ 1 bin of turn."""
        grid, count = self.grid, len(self.grid.headings)
        windows = [{tuple(o) for o in window_moves(grid.resolution, h).tolist()} for h in grid.headings]
        out = []
        for k, heading in enumerate(grid.headings):
            rows = []
            c, s = math.cos(heading), math.sin(heading)
            for turn in (-1, 0, 1):
                target = (k + turn) % count
                for di, dj in sorted(windows[k] & windows[target]):
                    world = np.array([di, dj]) * grid.resolution
                    local = np.array([c * world[0] + s * world[1], -s * world[0] + c * world[1]])
                    nearest = int(np.argmin(np.linalg.norm(directions - local, axis=1)))
                    rows.append((di, dj, target, nearest, float(np.hypot(*world))))
            table = np.array(rows, dtype=float)
            out.append((table[:, 0].astype(np.intp), table[:, 1].astype(np.intp), table[:, 2].astype(np.intp),
                        table[:, 3].astype(np.intp), table[:, 4]))
        return out

    def _edge_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``successor`` (N, S), ``direction`` (N, S) and ``step`` (N, S, M) of the class docstring."""
        settings, grid = self.settings, self.grid
        count, (nx, ny) = len(grid.headings), grid.shape
        n, modes = self.valid.size, len(CONTACT_MODES)
        width = max(len(m[0]) for m in self._moves)
        successor = np.full((n, width), -1, dtype=np.intp)
        direction = np.zeros((n, width), dtype=np.intp)
        step = np.full((n, width, modes), np.inf)
        windows = np.arange(n)
        cells, headings = np.divmod(windows, count)
        i, j = np.divmod(cells, ny)
        for k, (di, dj, target, towards, length) in enumerate(self._moves):
            rows = windows[(headings == k) & self.valid]
            ni, nj = i[rows, None] + di[None, :], j[rows, None] + dj[None, :]
            inside = (ni >= 0) & (ni < nx) & (nj >= 0) & (nj < ny)
            to = np.where(inside, (ni * ny + nj) * count + target[None, :], 0)
            ok = inside & self.valid[to]
            successor[rows, :len(di)] = np.where(ok, to, -1)
            direction[rows, :len(di)] = towards[None, :]
            traversability = self.cost[rows[:, None], towards[None, :], :]
            cost = (length + settings.w_s)[None, :, None] + settings.w_tr * traversability
            allowed = ok[:, :, None] & self.allowed[rows][:, None, :] & self.allowed[to]
            step[rows, :len(di)] = np.where(allowed, cost, np.inf)
        return successor, direction, step

    def _heuristic(self, windows: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Eq. 5.4 of each window: ``d + w_s d / d_t,max``."""
        grid = self.grid
        i, j = np.divmod(np.asarray(windows) // len(grid.headings), grid.shape[1])
        d = np.hypot(grid.lower[0] + i * grid.resolution - goal[0], grid.lower[1] + j * grid.resolution - goal[1])
        return d + self.settings.w_s * d / self.longest

    def plan(self, start: tuple[float, float, float], goal: tuple[float, float]) -> GuidingPath | None:
        """The Eq. 5.3-optimal path from the start pose to the goal cell (any heading, any mode); None if none.

        The start cell may take any mode its palms allow (m_1 of Eq. 5.2 is free).
        """
        grid, modes, count = self.grid, len(CONTACT_MODES), len(self.grid.headings)
        goal_xy = np.asarray(goal, dtype=float)
        gi, gj, _ = grid.cell(goal_xy[0], goal_xy[1], 0.0)
        si, sj, sk = grid.cell(*start)
        first = (si * grid.shape[1] + sj) * count + sk
        if not self.valid[first]:
            return None
        goal_windows = (gi * grid.shape[1] + gj) * count + np.arange(count)
        sources = [first * modes + m for m in np.flatnonzero(self.allowed[first]).tolist()]
        search = self._dijkstra if self.settings.search == "dijkstra" else self._astar
        chain = search(sources, goal_windows, goal_xy)
        return None if chain is None else self._path(chain)

    def _astar(self, sources: list[int], goal_windows: np.ndarray, goal: np.ndarray) -> list[int] | None:
        """A* with Eq. 5.4 over the states ``window · M + mode``; the state chain start → goal."""
        settings, modes = self.settings, len(CONTACT_MODES)
        size = self.valid.size * modes
        # the successor states of every state's window, a missing successor pointing past the end, where g = −inf
        targets_of = np.where(self.successor >= 0, self.successor, self.valid.size)[:, :, None] * modes \
            + np.arange(modes)[None, None, :]
        g = np.full(size + modes, np.inf)
        g[size:] = -np.inf
        parent = np.full(size + modes, -1, dtype=np.intp)
        closed = np.zeros(size, dtype=bool)
        heuristic = np.repeat(self._heuristic(np.arange(self.valid.size), goal), modes)
        targets = set(goal_windows.tolist())
        switch = settings.w_m * (np.arange(modes)[:, None] != np.arange(modes)[None, :])   # (m, m')
        heap = [(float(heuristic[s]), s) for s in sources]
        g[sources] = 0.0
        heapq.heapify(heap)
        expansions = 0
        while heap and expansions < settings.max_expansions:
            _, state = heapq.heappop(heap)
            if closed[state]:
                continue
            closed[state] = True
            window, mode = divmod(state, modes)
            if window in targets:
                chain = [state]
                while parent[chain[-1]] >= 0:
                    chain.append(int(parent[chain[-1]]))
                return chain[::-1]
            expansions += 1
            total = g[state] + self.step[window] + switch[mode]                       # (S, M)
            states = targets_of[window]
            better = total < g[states]
            if not better.any():
                continue
            improved, values = states[better], total[better]
            g[improved] = values
            parent[improved] = state
            for s, f in zip(improved.tolist(), (values + heuristic[improved]).tolist()):
                heapq.heappush(heap, (f, s))
        return None

    def _dijkstra(self, sources: list[int], goal_windows: np.ndarray, goal: np.ndarray) -> list[int] | None:
        """scipy's Dijkstra over the explicit graph: ``arrived (w, m) → leaving (w, m')`` costs the mode change,
        ``leaving (w, m') → arrived (w', m')`` the tabulated step; the cheapest goal state's chain."""
        modes, n = len(CONTACT_MODES), self.valid.size
        arrived = n * modes
        w, s, m = np.nonzero(np.isfinite(self.step))
        move_from = arrived + w * modes + m
        move_to = self.successor[w, s] * modes + m
        move_cost = self.step[w, s, m]
        live = np.flatnonzero(self.valid)
        a, b = np.meshgrid(np.arange(modes), np.arange(modes), indexing="ij")
        switch_from = (live[:, None] * modes + a.ravel()[None, :]).ravel()
        switch_to = arrived + (live[:, None] * modes + b.ravel()[None, :]).ravel()
        switch_cost = np.tile(self.settings.w_m * (a != b).ravel() + 1e-12, len(live))
        graph = sparse.csr_matrix((np.r_[move_cost, switch_cost], (np.r_[move_from, switch_from],
                                                                  np.r_[move_to, switch_to])),
                                  shape=(2 * arrived, 2 * arrived))
        distance, predecessor, _ = dijkstra(graph, indices=sources, min_only=True, return_predecessors=True)
        ends = (goal_windows[:, None] * modes + np.arange(modes)[None, :]).ravel()
        best = int(ends[np.argmin(distance[ends])])
        if not np.isfinite(distance[best]):
            return None
        chain = [best]
        while predecessor[chain[-1]] >= 0:
            chain.append(int(predecessor[chain[-1]]))
        return [c for c in chain[::-1] if c < arrived]

    def _path(self, chain: list[int]) -> GuidingPath:
        """The guiding path of a state chain, with each edge's mode and Δg_tr."""
        modes, grid = len(CONTACT_MODES), self.grid
        count = len(grid.headings)
        windows = np.array([s // modes for s in chain])
        edge_modes = np.array([s % modes for s in chain[1:]], dtype=int)
        cells, headings = np.divmod(windows, count)
        i, j = np.divmod(cells, grid.shape[1])
        poses = np.column_stack([grid.lower[0] + i * grid.resolution, grid.lower[1] + j * grid.resolution,
                                 grid.headings[headings]])
        costs = []
        for a, b, m in zip(windows[:-1], windows[1:], edge_modes):
            slot = int(np.flatnonzero(self.successor[a] == b)[0])
            costs.append(self.cost[a, self.direction[a, slot], m])
        return GuidingPath(poses, edge_modes, np.array(costs, dtype=float))
