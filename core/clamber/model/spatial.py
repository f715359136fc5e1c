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
NEAR_CACHE_SIZE = 65536        # cell ranges whose surface lists are kept (the cache is emptied when full)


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
        self._near: dict[tuple[int, int, int, int], np.ndarray] = {}   # cell bounds -> near_indices
        self._masks: dict[tuple[object, ...], np.ndarray] = {}          # query filter -> eligible surfaces
        self._prepare_batches()

    def _prepare_batches(self) -> None:
        """Per-surface arrays for the batched queries.

        For the vertical projection: the plane ``z = a x + b y + c`` and the
        XY half-planes. For ray casting and footprints: normals, origins,
        rotations and the half-planes in each surface's own frame
        (:attr:`Surface.halfplanes`). Half-planes are padded to the largest
        vertex count with ``0 · p <= +inf`` (never violated).
        """
        n = len(self.surfaces)
        width = max(len(s.vertices) for s in self.surfaces) if n else 3
        self.normals = np.array([s.normal for s in self.surfaces]).reshape(n, 3)
        self.origins = np.array([s.origin for s in self.surfaces]).reshape(n, 3)
        self.rotations = np.array([s.rotation for s in self.surfaces]).reshape(n, 3, 3)
        self.local_a = np.zeros((n, width, 2))
        self.local_b = np.full((n, width), np.inf)
        for s in self.surfaces:
            a, b = s.halfplanes
            self.local_a[s.index, :len(b)] = a
            self.local_b[s.index, :len(b)] = b
        # contiguous operands for the stacked matrix products of the batched queries
        self._offsets = np.einsum("ij,ij->i", self.origins, self.normals)        # o_s · n_s
        self.rotations_xy = np.ascontiguousarray(self.rotations[:, :, :2])     # world -> surface x, y
        self.local_at = np.ascontiguousarray(self.local_a.transpose(0, 2, 1))  # (n, 2, width)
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

    def project_down_batch(self, xy: FloatArray, z_reference: float | FloatArray, window: float,
                           kinds: tuple[str, ...] = ("ground", "any"),
                           max_tilt: float = math.pi / 2 - 1e-3) -> tuple[np.ndarray, FloatArray]:
        """Vertical projection of many XY points at once (Fig. 3.1 middle).

        For each point, the highest surface (of ``kinds``, tilt below ``max_tilt``)
        whose height there is within ``window`` (m) of ``z_reference`` (one
        height for all points, or one per point).

        Returns
        -------
        surface indices (−1 where none) and heights z (m).
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        found = np.full(len(xy), -1)
        heights = np.full(len(xy), -np.inf)
        if not len(xy):
            return found, heights
        kinds = tuple(kinds)
        mask = self._masks.get(("down", kinds, max_tilt))
        if mask is None:
            kind_ok = np.isin(self._kind, kinds) if len(self._kind) else np.zeros(0, dtype=bool)
            mask = self._masks["down", kinds, max_tilt] = kind_ok & (self._tilt <= max_tilt) & \
                ~np.isnan(self._plane[:, 0])
        idx = self.near_indices(xy.min(axis=0), xy.max(axis=0))
        idx = idx[mask[idx]]
        if not len(idx):
            return found, np.full(len(xy), np.nan)
        plane = self._plane[idx]
        z = xy[:, 0:1] * plane[:, 0] + xy[:, 1:2] * plane[:, 1] + plane[:, 2]
        slack = (xy @ self._xy_a[idx].reshape(-1, 2).T).reshape(len(xy), len(idx), -1) - self._xy_b[idx][None]
        reference = np.asarray(z_reference, dtype=float).reshape(-1, 1)
        inside = np.all(slack <= 1e-9, axis=2) & (np.abs(z - reference) <= window)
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
        return [self.surfaces[i] for i in self.near_indices(lo, hi).tolist()]

    def near_indices(self, lo: FloatArray, hi: FloatArray) -> np.ndarray:
        """Indices (sorted) of the surfaces of :meth:`near`, computed once per range of grid cells."""
        bounds = self._cell_bounds(lo, hi)
        found = self._near.get(bounds)
        if found is not None:
            return found
        members: set[int] = set(self._large)
        i0, j0, i1, j1 = bounds
        if self._cell_count(lo, hi) <= len(self._cells):
            for key in self._cell_range(lo, hi):
                members.update(self._cells.get(key, ()))
        else:  # a query box larger than the occupied grid: walk the occupied cells instead
            for (i, j), inside in self._cells.items():
                if i0 <= i <= i1 and j0 <= j <= j1:
                    members.update(inside)
        if len(self._near) >= NEAR_CACHE_SIZE:
            self._near.clear()
        found = self._near[bounds] = np.array(sorted(members), dtype=np.intp)
        return found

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
        """First surface (of ``kinds``) hit from its free side by a ray, within ``max_distance`` (m).

        One ray of :meth:`raycast_batch`.
        """
        found, points, distances = self.raycast_batch(np.reshape(origin, (1, 3)), np.reshape(direction, (1, 3)),
                                                      max_distance, kinds)
        if found[0] < 0:
            return None
        return Hit(self.surfaces[int(found[0])], points[0], float(distances[0]))

    def raycast_batch(self, origins: FloatArray, directions: FloatArray, max_distance: float,
                      kinds: tuple[str, ...] = ("wall", "any")) -> tuple[np.ndarray, FloatArray, FloatArray]:
        """Many rays at once (the palm rays of Fig. 3.1 right): the first surface each hits from its free side.

        Parameters
        ----------
        origins, directions
            ``(r, 3)`` ray origins (m) and directions (any length, normalised here).
        max_distance
            Ray length (m).
        kinds
            Surface kinds a ray may hit.

        Returns
        -------
        surface indices ``(r,)`` (−1 where nothing is hit), hit points ``(r, 3)``
        (NaN where none) and distances ``(r,)`` along the ray (m, +inf where none).
        Of surfaces hit at the same distance the lowest index wins.
        """
        origins = np.asarray(origins, dtype=float).reshape(-1, 3)
        directions = np.asarray(directions, dtype=float).reshape(-1, 3)
        directions = directions / np.linalg.norm(directions, axis=1, keepdims=True)
        rays = len(origins)
        found = np.full(rays, -1)
        points = np.full((rays, 3), np.nan)
        distances = np.full(rays, np.inf)
        if not rays:
            return found, points, distances
        ends = origins + directions * max_distance
        lo = np.minimum(origins, ends)[:, :2].min(axis=0)
        hi = np.maximum(origins, ends)[:, :2].max(axis=0)
        kinds = tuple(kinds)
        mask = self._masks.get(("ray", kinds))
        if mask is None:
            mask = self._masks["ray", kinds] = np.isin(self._kind, kinds) if len(self._kind) else \
                np.zeros(0, dtype=bool)
        idx = self.near_indices(lo, hi)
        idx = idx[mask[idx]]
        if not len(idx):
            return found, points, distances
        normals, surface_origins = self.normals[idx], self.origins[idx]
        facing = directions @ normals.T                                              # (r, k)
        reach = self._offsets[idx] - origins @ normals.T                            # (o_s - o_r) · n_s
        with np.errstate(divide="ignore", invalid="ignore"):
            t = reach / facing
        valid = (facing < -1e-9) & (t >= 0.0) & (t <= max_distance)
        t = np.where(valid, t, 0.0)
        hits = origins[:, None] + t[..., None] * directions[:, None]                 # (r, k, 3)
        local = (hits - surface_origins[None]).transpose(1, 0, 2) @ self.rotations_xy[idx]   # (k, r, 2)
        slack = local @ self.local_at[idx] - self.local_b[idx][:, None, :]                    # (k, r, w)
        t = np.where(valid & (np.max(slack, axis=2).T <= 0.0), t, np.inf)
        best = np.argmin(t, axis=1)
        rows = np.arange(rays)
        hit = np.isfinite(t[rows, best])
        found[hit] = idx[best[hit]]
        distances[hit] = t[rows, best][hit]
        points[hit] = hits[rows, best][hit]
        return found, points, distances
