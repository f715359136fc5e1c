"""Spatial index over contact surfaces: vertical projection and ray casting.

Contacts are projected onto surfaces along world Z (Fig. 3.1 middle) and palm
contacts are found by ray-casting from the shoulders (Ch. III §3.2). Both
queries look only at the surfaces whose XY bounding boxes share a grid cell
with the query, so they do not scan every surface.
"""
from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from clamber.model.geometry import FloatArray
from clamber.model.types import Surface

VERTICAL_EPS = 1e-6
MAX_CELLS_PER_SURFACE = 4096   # a larger surface is kept in a list every query checks, not in the grid


@dataclass(frozen=True)
class Hit:
    """A query result: the surface, the world point on it, and the distance along the query (m)."""

    surface: Surface
    point: FloatArray
    distance: float


class SurfaceIndex:
    """Uniform XY hash grid of surface bounding boxes.

    Parameters
    ----------
    surfaces
        The environment's surfaces.
    cell
        Grid cell size (m). 0.5 m keeps a few surfaces per cell in the
        dissertation's scenes.
    """

    def __init__(self, surfaces: Sequence[Surface], cell: float = 0.5) -> None:
        self.surfaces = tuple(surfaces)
        self.cell = float(cell)
        self._cells: dict[tuple[int, int], list[int]] = defaultdict(list)
        self._large: list[int] = []
        for s in self.surfaces:
            lo, hi = s.vertices[:, :2].min(axis=0), s.vertices[:, :2].max(axis=0)
            if self._cell_count(lo, hi) > MAX_CELLS_PER_SURFACE:
                self._large.append(s.index)
                continue
            for key in self._cell_range(lo, hi):
                self._cells[key].append(s.index)
        self._prepare_batches()

    def _prepare_batches(self) -> None:
        """Per surface: plane z = a x + b y + c and XY half-planes (padded), for batched projection."""
        n = len(self.surfaces)
        width = max(len(s.vertices) for s in self.surfaces) if n else 3
        self._plane = np.full((n, 3), np.nan)
        self._xy_a = np.zeros((n, width, 2))
        self._xy_b = np.full((n, width), np.inf)
        self._tilt = np.array([s.tilt for s in self.surfaces]) if n else np.zeros(0)
        self._kind = np.array([s.kind for s in self.surfaces]) if n else np.zeros(0, dtype=str)
        for s in self.surfaces:
            nx, ny, nz = s.normal
            if abs(nz) < VERTICAL_EPS:
                continue
            self._plane[s.index] = (-nx / nz, -ny / nz, float(s.origin @ s.normal) / nz)
            xy = s.vertices[:, :2] if nz > 0 else s.vertices[::-1, :2]
            edges = np.roll(xy, -1, axis=0) - xy
            outward = np.column_stack([edges[:, 1], -edges[:, 0]])
            length = np.linalg.norm(outward, axis=1, keepdims=True)
            outward /= np.where(length > 0.0, length, 1.0)   # an edge seen end-on (near-vertical surface)
            k = len(xy)
            self._xy_a[s.index, :k] = outward
            self._xy_b[s.index, :k] = np.einsum("ij,ij->i", outward, xy)

    def project_down_batch(self, xy: FloatArray, z_reference: float, window: float,
                           kinds: tuple[str, ...] = ("ground", "any"),
                           max_tilt: float = math.pi / 2 - 1e-3) -> tuple[np.ndarray, FloatArray]:
        """Vertical projection of many XY points at once (Fig. 3.1 middle).

        For each point, the highest surface (of ``kinds``, tilt below ``max_tilt``)
        whose height there is within ``window`` (m) of ``z_reference``.

        Returns
        -------
        surface indices (−1 where none) and heights z (m).
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        found = np.full(len(xy), -1)
        heights = np.full(len(xy), -np.inf)
        if not len(xy):
            return found, heights
        candidates = [s.index for s in self.near(xy.min(axis=0), xy.max(axis=0))
                      if s.kind in kinds and self._tilt[s.index] <= max_tilt and not np.isnan(self._plane[s.index, 0])]
        if not candidates:
            return found, np.full(len(xy), np.nan)
        idx = np.array(candidates)
        plane = self._plane[idx]
        z = xy[:, 0:1] * plane[:, 0] + xy[:, 1:2] * plane[:, 1] + plane[:, 2]
        slack = np.einsum("pd,skd->psk", xy, self._xy_a[idx]) - self._xy_b[idx][None]
        inside = np.all(slack <= 1e-9, axis=2) & (np.abs(z - z_reference) <= window)
        masked = np.where(inside, z, -np.inf)
        best = np.argmax(masked, axis=1)
        rows = np.arange(len(xy))
        hit = np.isfinite(masked[rows, best])
        found[hit] = idx[best[hit]]
        heights = np.where(hit, masked[rows, best], np.nan)
        return found, heights

    def _cell_bounds(self, lo: FloatArray, hi: FloatArray) -> tuple[int, int, int, int]:
        return (math.floor(lo[0] / self.cell), math.floor(lo[1] / self.cell),
                math.floor(hi[0] / self.cell), math.floor(hi[1] / self.cell))

    def _cell_count(self, lo: FloatArray, hi: FloatArray) -> int:
        i0, j0, i1, j1 = self._cell_bounds(lo, hi)
        return max(0, i1 - i0 + 1) * max(0, j1 - j0 + 1)

    def _cell_range(self, lo: FloatArray, hi: FloatArray) -> Iterable[tuple[int, int]]:
        i0, j0, i1, j1 = self._cell_bounds(lo, hi)
        return ((i, j) for i in range(i0, i1 + 1) for j in range(j0, j1 + 1))

    def near(self, lo: FloatArray, hi: FloatArray) -> list[Surface]:
        """Surfaces whose XY bounding box may meet the XY box ``[lo, hi]``."""
        lo, hi = np.asarray(lo), np.asarray(hi)
        found: set[int] = set(self._large)
        if self._cell_count(lo, hi) <= len(self._cells):
            for key in self._cell_range(lo, hi):
                found.update(self._cells.get(key, ()))
        else:  # a query box larger than the occupied grid: walk the occupied cells instead
            i0, j0, i1, j1 = self._cell_bounds(lo, hi)
            for (i, j), members in self._cells.items():
                if i0 <= i <= i1 and j0 <= j <= j1:
                    found.update(members)
        return [self.surfaces[i] for i in sorted(found)]

    def project_down(self, x: float, y: float, kinds: tuple[str, ...] = ("ground", "any"),
                     max_tilt: float = math.pi / 2 - 1e-3) -> list[Hit]:
        """Surfaces directly above or below ``(x, y)``, highest first.

        Only surfaces of the given ``kinds`` with a tilt below ``max_tilt`` (rad)
        are considered; ``distance`` of a hit is its height ``z``.
        """
        key = (math.floor(x / self.cell), math.floor(y / self.cell))
        hits: list[Hit] = []
        for i in (*self._cells.get(key, ()), *self._large):
            s = self.surfaces[i]
            if s.kind not in kinds or abs(s.normal[2]) < VERTICAL_EPS or s.tilt > max_tilt:
                continue
            n, o = s.normal, s.origin
            z = o[2] - (n[0] * (x - o[0]) + n[1] * (y - o[1])) / n[2]
            point = np.array([x, y, z])
            if s.inside_margin(point) >= -1e-9:
                hits.append(Hit(s, point, float(z)))
        hits.sort(key=lambda h: -h.distance)
        return hits

    def raycast(self, origin: FloatArray, direction: FloatArray, max_distance: float,
                kinds: tuple[str, ...] = ("wall", "any")) -> Hit | None:
        """First surface (of ``kinds``) hit from its free side by a ray, within ``max_distance`` (m)."""
        origin = np.asarray(origin, dtype=float)
        direction = np.asarray(direction, dtype=float)
        direction = direction / np.linalg.norm(direction)
        end = origin + direction * max_distance
        lo, hi = np.minimum(origin, end)[:2], np.maximum(origin, end)[:2]
        best: Hit | None = None
        for s in self.near(lo, hi):
            if s.kind not in kinds:
                continue
            facing = float(direction @ s.normal)
            if facing >= -1e-9:
                continue
            t = float((s.origin - origin) @ s.normal) / facing
            if t < 0.0 or t > max_distance or (best is not None and t >= best.distance):
                continue
            point = origin + t * direction
            if s.inside_margin(point) >= 0.0:
                best = Hit(s, point, t)
        return best
