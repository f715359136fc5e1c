"""Contact-point grids and their clearance scores (Ch. V §5.5, Fig. 5.4, Eq. 5.6).

Each surface frame is discretised into a grid of contact points ``C_p,i``. A
point is *in collision* when it lies outside its polygon or when the segment
from it along the surface normal (``cover`` m, 0.5 m in the released code)
meets another surface or a box obstacle (the light-grey surface covered by the
dark-grey one of Fig. 5.4). The clearance ``δ(c_p)`` of a collision-free point
is its distance to the closest contact point in collision (an exact Euclidean
distance transform of the grid) less half a grid step (the obstacle's edge
lies between the two points, on average half a step from the point in
collision), and its score is Eq. 5.6: the linear ramp

    S(c_p) = clip((δ − r_ins) / (r_cir − r_ins), 0, 1)

between the end effector's inscribed and circumscribed radii (half width and
half diagonal of its contact rectangle).

For the feet the points of the ground surfaces are also projected onto one
XY grid (the highest ground surface over each XY cell), so that a foot's score
is a table look-up by its XY position (§5.5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from clamber.model.types import Environment

#: Surface kinds a foot may stand on and a palm may touch (as the core's transition model uses them).
FOOT_KINDS: tuple[str, ...] = ("ground", "any")
PALM_KINDS: tuple[str, ...] = ("wall", "any")


def clearance_score(clearance: np.ndarray, r_ins: float, r_cir: float) -> np.ndarray:
    """Eq. 5.6: 0 below ``r_ins``, 1 from ``r_cir`` on, linear in between."""
    return np.clip((np.asarray(clearance, dtype=float) - r_ins) / (r_cir - r_ins), 0.0, 1.0)


def _covered(environment: Environment, surface: int, points: np.ndarray, cover: float,
             bounds: np.ndarray) -> np.ndarray:
    """Whether the normal segment ``[p, p + cover n]`` of each point of ``surface`` meets anything else;
    ``bounds`` ``(S, 6)``: every surface's world bounding box (lower, upper)."""
    index = environment.index
    normal = index.normals[surface]
    hit = np.zeros(len(points), dtype=bool)
    ends = points + cover * normal
    lo = np.minimum(points.min(axis=0), ends.min(axis=0))
    hi = np.maximum(points.max(axis=0), ends.max(axis=0))
    others = index.near_indices(lo[:2], hi[:2])
    # a crossing lies in both the segments' box and the other polygon's box
    others = others[(others != surface) & np.all(bounds[others, :3] <= hi + 1e-6, axis=1)
                    & np.all(bounds[others, 3:] >= lo - 1e-6, axis=1)]
    facing = index.normals[others] @ normal                                          # (k,)
    others, facing = others[np.abs(facing) >= 1e-9], facing[np.abs(facing) >= 1e-9]
    if len(others):
        normals = index.normals[others]
        offsets = np.einsum("ij,ij->i", index.origins[others], normals)
        t = (offsets[None, :] - points @ normals.T) / facing[None, :]                 # (p, k)
        row, which = np.divmod(np.flatnonzero((t > 1e-3) & (t <= cover)), len(others))
        crossing = points[row] + t[row, which, None] * normal
        other = others[which]
        local = np.einsum("ni,nij->nj", crossing - index.origins[other], index.rotations_xy[other])
        inside = np.all(np.einsum("nj,njw->nw", local, index.local_at[other]) <= index.local_b[other] + 1e-9, axis=1)
        hit[row[inside]] = True
    for box in environment.obstacles:
        rotation, half = box.rotation, 0.5 * np.asarray(box.size, dtype=float)
        start = (points - box.center) @ rotation
        direction = rotation.T @ normal * cover
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = (-half - start) / direction
            t1 = (half - start) / direction
        near = np.where(direction == 0.0, np.where(np.abs(start) <= half, -np.inf, np.inf), np.minimum(t0, t1))
        far = np.where(direction == 0.0, np.where(np.abs(start) <= half, np.inf, -np.inf), np.maximum(t0, t1))
        enter, leave = near.max(axis=1), far.min(axis=1)
        hit |= (enter <= leave) & (leave >= 0.0) & (enter <= 1.0)
    return hit


@dataclass(frozen=True)
class ContactPointGrids:
    """The clearance ``δ`` (m) of every surface's contact points, stored flat.

    Surface ``s`` has a grid of ``shape[s]`` points at ``lower[s] + (i, j) ·
    resolution`` in its own frame (``Surface.to_local``), padded by one point
    in collision on every side; its clearances are ``clearance[offset[s]:
    offset[s] + shape[s][0] * shape[s][1]]`` in row-major order.
    """

    resolution: float
    clearance: np.ndarray
    offset: np.ndarray
    shape: np.ndarray
    lower: np.ndarray

    def lookup(self, environment: Environment, surfaces: np.ndarray, points: np.ndarray) -> np.ndarray:
        """``δ`` (m) of the contact point nearest each world point on its surface (0 off the grid)."""
        surfaces = np.asarray(surfaces, dtype=np.intp)
        index = environment.index
        local = np.einsum("ni,nij->nj", np.asarray(points, dtype=float) - index.origins[surfaces],
                          index.rotations_xy[surfaces])
        cell = np.floor((local - self.lower[surfaces]) / self.resolution + 0.5).astype(np.intp)
        shape = self.shape[surfaces]
        inside = np.all((cell >= 0) & (cell < shape), axis=1)
        flat = self.offset[surfaces] + cell[:, 0] * shape[:, 1] + cell[:, 1]
        return np.where(inside, self.clearance[np.where(inside, flat, 0)], 0.0)


def contact_point_grids(environment: Environment, resolution: float = 0.025,
                        cover: float = 0.5) -> ContactPointGrids:
    """The contact-point grid and clearance of every surface (Fig. 5.4)."""
    chunks, offsets, shapes, lowers = [], [], [], []
    total = 0
    bounds = np.array([np.r_[s.vertices.min(axis=0), s.vertices.max(axis=0)]
                       for s in environment.surfaces]).reshape(-1, 6)
    for surface in environment.surfaces:
        lo = surface.vertices_2d.min(axis=0) - resolution
        counts = np.floor((surface.vertices_2d.max(axis=0) + resolution - lo) / resolution).astype(int) + 1
        i, j = np.meshgrid(np.arange(counts[0]), np.arange(counts[1]), indexing="ij")
        local = lo + resolution * np.column_stack([i.ravel(), j.ravel()])
        a, b = surface.halfplanes
        free = np.all(local @ a.T <= b + 1e-9, axis=1)
        world = surface.origin + local @ surface.rotation[:, :2].T
        if free.any():
            free[np.flatnonzero(free)] = ~_covered(environment, surface.index, world[free], cover, bounds)
        steps = distance_transform_edt(free.reshape(counts))
        chunks.append((np.maximum(steps - 0.5, 0.0) * resolution).ravel())
        offsets.append(total)
        shapes.append(counts)
        lowers.append(lo)
        total += int(counts.prod())
    return ContactPointGrids(float(resolution), np.concatenate(chunks) if chunks else np.zeros(0),
                             np.array(offsets, dtype=np.intp), np.array(shapes, dtype=np.intp).reshape(-1, 2),
                             np.array(lowers, dtype=float).reshape(-1, 2))


@dataclass(frozen=True)
class FootScoreGrid:
    """Eq. 5.6 foot scores on one XY grid (§5.5): the highest ground surface over each cell.

    Cell ``(i, j)`` is the XY point ``lower + (i, j) · resolution``; ``score``
    and ``height`` (m, NaN where no ground) are ``(nx, ny)``. The grid is
    padded by ``margin`` cells of score 0 on every side, so a look-up up to
    ``margin`` cells outside the environment needs no bounds check.
    """

    resolution: float
    lower: np.ndarray
    score: np.ndarray
    height: np.ndarray
    margin: int

    def cell(self, xy: np.ndarray) -> np.ndarray:
        """``(…, 2)`` integer cell of the grid point nearest each XY point."""
        return np.floor((np.asarray(xy, dtype=float) - self.lower) / self.resolution + 0.5).astype(np.intp)


def foot_score_grid(environment: Environment, grids: ContactPointGrids, r_ins: float, r_cir: float,
                    max_tilt: float = math.radians(40.0), margin: float = 0.8) -> FootScoreGrid:
    """Project the ground surfaces' contact points onto an XY grid of ``grids.resolution`` (m)."""
    resolution = grids.resolution
    feet = [s for s in environment.surfaces
            if s.kind in FOOT_KINDS and s.normal[2] > 1e-6 and s.tilt <= max_tilt]
    pad = int(math.ceil(margin / resolution))
    if feet:
        lo = np.min([s.vertices[:, :2].min(axis=0) for s in feet], axis=0)
        hi = np.max([s.vertices[:, :2].max(axis=0) for s in feet], axis=0)
    else:
        lo = hi = np.zeros(2)
    lower = np.floor(lo / resolution) * resolution - pad * resolution
    counts = np.floor((hi - lower) / resolution).astype(int) + 1 + pad
    height = np.full(counts, -np.inf)
    clearance = np.zeros(counts)
    for s in feet:
        first = np.maximum(np.floor((s.vertices[:, :2].min(axis=0) - lower) / resolution).astype(int), 0)
        last = np.minimum(np.ceil((s.vertices[:, :2].max(axis=0) - lower) / resolution).astype(int), counts - 1)
        i, j = np.meshgrid(np.arange(first[0], last[0] + 1), np.arange(first[1], last[1] + 1), indexing="ij")
        i, j = i.ravel(), j.ravel()
        xy = lower + resolution * np.column_stack([i, j])
        z = s.origin[2] - ((xy - s.origin[:2]) @ s.normal[:2]) / s.normal[2]
        world = np.column_stack([xy, z])
        a, b = s.halfplanes
        inside = np.all(s.to_local(world)[:, :2] @ a.T <= b + 1e-9, axis=1) & (z > height[i, j])
        i, j, world = i[inside], j[inside], world[inside]
        height[i, j] = world[:, 2]
        clearance[i, j] = grids.lookup(environment, np.full(len(world), s.index), world)
    score = np.where(np.isfinite(height), clearance_score(clearance, r_ins, r_cir), 0.0)
    return FootScoreGrid(resolution, lower, score, np.where(np.isfinite(height), height, np.nan), pad)
