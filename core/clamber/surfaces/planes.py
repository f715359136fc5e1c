"""Planar regions of real geometry: mesh facets, region growing on clouds and height maps.

Every input ends as a graph whose nodes (triangles, points, cells) carry a
unit normal and whose edges join neighbours that agree in normal (within
``angle``) and plane offset (within ``offset``); the connected components are
the planar regions (region growing with a tolerance, as trimesh's coplanar
facets but also across noise). Each region gets its best-fit plane and its
outline as a shapely polygon in that plane's frame.
"""
from __future__ import annotations

import functools
import math
import sys
from collections import Counter
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from clamber.interfaces.surface_source import SceneGeometry

PROGRESS_SIZE = 200_000   # inputs at least this large report progress on stderr
NOISE_FACTOR = 3.0        # a region is flat within this many times its points' median noise
FRAGMENT_AREA = 0.08      # m^2: a piece split off a merged region below it is a crease strip, dropped
DENSE_VOXEL = 4           # voxels of this many points are averaged across their 3 x 3 x 3 block
PLANARITY = 0.25          # ... when that block is a plane: its smallest variance below this share of the next
CLOSING = 2.0             # outlines are closed over gaps of up to this many cells (unsampled cells)


@dataclass(frozen=True)
class Region:
    """A planar region: plane ``normal · p = offset``, frame ``origin + u x + v y``, outline in (x, y).

    ``extent`` is the outline before it was moved inwards (a cloud's), ``None`` when that is ``outline``.
    """

    normal: np.ndarray
    offset: float
    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    outline: shapely.Geometry
    extent: shapely.Geometry | None = None   # where the geometry is, when ``outline`` was inset from it
    contact: bool = True                     # False: sensed geometry that is no contact surface (a crease strip)

    def lift(self, xy: np.ndarray) -> np.ndarray:
        """World points of plane coordinates ``xy`` (n×2)."""
        return self.origin + np.outer(xy[:, 0], self.u) + np.outer(xy[:, 1], self.v)


def progress(message: str, size: int) -> None:
    if size >= PROGRESS_SIZE:
        print(f"clamber surfaces: {message}", file=sys.stderr, flush=True)


def plane_frame(normal: np.ndarray, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal ``u, v`` with ``u × v = normal`` (``u`` horizontal unless the plane is)."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(helper, normal) if abs(normal[2]) < 0.9 else np.cross(normal, np.cross(helper, normal))
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def agreeing(pairs: np.ndarray, normals: np.ndarray, offsets_i: np.ndarray, offsets_j: np.ndarray,
             angle: float, offset: float) -> np.ndarray:
    """The neighbour pairs that agree in normal (within ``angle``) and plane offset (within ``offset``)."""
    keep = (np.einsum("ij,ij->i", normals[pairs[:, 0]], normals[pairs[:, 1]]) >= math.cos(angle)) \
        & (np.abs(offsets_i - offsets_j) <= offset)
    return pairs[keep]


def components(count: int, pairs: np.ndarray) -> np.ndarray:
    """Connected-component label of each of ``count`` nodes joined by ``pairs`` (region growing)."""
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(count, count))
    return connected_components(graph, directed=False)[1]


def groups(labels: np.ndarray) -> list[np.ndarray]:
    """The node indices of each label, in label order."""
    order = np.argsort(labels, kind="stable")
    return np.split(order, np.flatnonzero(np.diff(labels[order])) + 1)


def fit_plane(points: np.ndarray, normal_hint: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """Least-squares plane (PCA) of ``points``, normal turned to agree with ``normal_hint``."""
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][2]
    if normal @ normal_hint < 0:
        normal = -normal
    return normal, float(normal @ centre), centre


def mesh_regions(geometry: SceneGeometry, angle: float, offset: float, min_area: float) -> list[Region]:
    """Regions of a triangle mesh: adjacent faces agreeing in normal and offset, unioned per plane."""
    import trimesh

    mesh = trimesh.Trimesh(geometry.points, geometry.triangles, process=True, validate=False)
    normals, areas = mesh.face_normals, mesh.area_faces
    offsets = np.einsum("ij,ij->i", normals, mesh.triangles_center)
    pairs = np.asarray(mesh.face_adjacency, dtype=np.int64).reshape(-1, 2)
    progress(f"{len(mesh.faces)} triangles, growing planar regions", len(mesh.faces))
    labels = components(len(normals), agreeing(pairs, normals, offsets[pairs[:, 0]], offsets[pairs[:, 1]],
                                               angle, offset))
    regions = []
    for faces in groups(labels):
        if areas[faces].sum() < min_area:
            continue
        weights = areas[faces]
        normal = (normals[faces] * weights[:, None]).sum(axis=0)
        normal /= np.linalg.norm(normal)
        centre = (mesh.triangles_center[faces] * weights[:, None]).sum(axis=0) / weights.sum()
        u, v = plane_frame(normal, centre)
        corners = mesh.triangles[faces] - centre
        xy = np.stack([corners @ u, corners @ v], axis=-1)
        outline = shapely.union_all(shapely.polygons(xy), grid_size=1e-7)
        regions.append(Region(normal, float(normal @ centre), centre, u, v, outline))
    return regions


def cell_outline(xy: np.ndarray, cell: float) -> shapely.Geometry:
    """Outline of points ``xy`` (n×2): the union of the occupied ``cell``-sized squares, by row runs."""
    ij = np.floor(xy / cell).astype(np.int64)
    ij -= ij.min(axis=0)
    occupied = np.zeros(ij.max(axis=0) + 1, dtype=bool)
    occupied[ij[:, 0], ij[:, 1]] = True
    steps = np.diff(np.pad(occupied.astype(np.int8), ((0, 0), (1, 1))), axis=1)   # runs along the second axis
    rows, starts = np.nonzero(steps == 1)
    _, stops = np.nonzero(steps == -1)   # row-major order: the k-th stop ends the k-th run
    boxes = shapely.box(rows, starts, rows + 1, stops)
    base = np.floor((xy / cell).min(axis=0))
    # to plane coordinates in one pass (as shapely.affinity's translate, then scale, round them)
    return shapely.transform(shapely.union_all(boxes), lambda corners: (corners + base) * cell + 0.0)


def voxel_average(points: np.ndarray, normals: np.ndarray | None,
                  size: float) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """One point per occupied ``size`` voxel: its points' mean, moved across the local plane onto the
    mean of the points in it and its 26 neighbours.

    The mean over the voxel alone is biased where a surface's noise straddles
    a voxel face (a floor at z = 0 with 5 mm noise splits into two layers of
    means ±4 mm apart, a tilted stone into terraces that tilt its local normals
    several degrees); the mean over the 3 × 3 × 3 block holds both sides of
    the noise, and on a plane it lies on the plane (measured: 4.8 mm → 0.2 mm
    spread of a rubble stone's points about its plane). Only the component
    across the block's plane (its covariance's smallest-eigenvalue direction)
    is taken, so that the point keeps its place along the surface and
    outlines do not shrink, and only in voxels of :data:`DENSE_VOXEL` points
    or more whose block is planar (:data:`PLANARITY`: not a sliver at an edge) (a sparse cloud's voxel holds one or two points: no layers, and a
    block of a dozen would only correlate their noise). Also returned, the
    noise of each point: the standard error of its mean across the block's
    plane (the block's spread ``sqrt(λ_min n / (n - 3))`` over the root of the
    points averaged; NaN for a block of 3 points or fewer).
    """
    centre = points.mean(axis=0)
    points = points - centre
    cells = np.floor(points / size).astype(np.int64)
    cells -= cells.min(axis=0) - 1                                 # a free layer around, for the neighbours
    extent = cells.max(axis=0) + 2
    keys = (cells[:, 0] * extent[1] + cells[:, 1]) * extent[2] + cells[:, 2]   # one integer per voxel
    voxels, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    neighbours = []
    for dx, dy, dz in np.ndindex(3, 3, 3):
        neighbour = voxels + ((dx - 1) * extent[1] + dy - 1) * extent[2] + dz - 1
        at = np.minimum(np.searchsorted(voxels, neighbour), len(voxels) - 1)
        hit = voxels[at] == neighbour
        neighbours.append((np.flatnonzero(hit), at[hit]))

    def block_sum(values: np.ndarray) -> np.ndarray:
        sums = np.column_stack([np.bincount(inverse, values[:, k], len(voxels)) for k in range(values.shape[1])])
        total = np.zeros_like(sums)
        for own, other in neighbours:
            total[own] += sums[other]
        return total
    own = np.column_stack([np.bincount(inverse, points[:, k], len(voxels)) for k in range(3)]) / counts[:, None]
    number = block_sum(np.ones((len(points), 1)))[:, 0]
    means = block_sum(points) / number[:, None]
    products = block_sum(np.einsum("ni,nj->nij", points, points).reshape(-1, 9)).reshape(-1, 3, 3)
    eigenvalues, eigenvectors = np.linalg.eigh(products / number[:, None, None]
                                               - np.einsum("ni,nj->nij", means, means))
    across = eigenvectors[:, :, 0]
    planar = number > 3
    spread = np.sqrt(np.maximum(eigenvalues[:, 0], 0.0) * number / np.maximum(number - 3, 1))  # one point's
    moved = planar & (counts >= DENSE_VOXEL) & (eigenvalues[:, 0] < PLANARITY * eigenvalues[:, 1])
    shift = np.einsum("ij,ij->i", means - own, across)
    averaged = own + np.where(moved, shift, 0.0)[:, None] * across   # moved across the plane only
    noise = np.where(planar, spread / np.sqrt(np.where(moved, number, counts)), np.nan)
    block_normals = None if normals is None else block_sum(normals) / number[:, None]
    return averaged + centre, block_normals, noise


def cloud_graph(points: np.ndarray, normals: np.ndarray | None, viewpoint: np.ndarray | None, cell: float,
                neighbours: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Normals by local PCA over the ``neighbours`` nearest points, the k-NN pairs, the outline cell."""
    count = len(points)
    progress(f"{count} points: normals by local PCA", count)
    spacing, near = cKDTree(points).query(points, k=min(neighbours, count))
    cell = max(cell, float(np.median(spacing[:, 1])))   # an occupancy cell holds a point, mostly
    if normals is None:
        local = points[near] - points[near].mean(axis=1, keepdims=True)
        normals = np.linalg.eigh(np.einsum("nki,nkj->nij", local, local))[1][:, :, 0]
        if viewpoint is not None:
            flip = np.einsum("ij,ij->i", normals, viewpoint - points) < 0
        else:   # seen from inside: a wall faces the cloud's vertical axis
            inward = points[:, :2].mean(axis=0) - points[:, :2]
            flip = np.einsum("ij,ij->i", normals[:, :2], inward) < 0
        flip = np.where(np.abs(normals[:, 2]) >= 0.5, normals[:, 2] < 0, flip)   # a ground patch faces up
        normals = np.where(flip[:, None], -normals, normals)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    pairs = np.column_stack([np.repeat(np.arange(count), near.shape[1] - 1), near[:, 1:].ravel()])
    return normals, pairs, cell


def point_regions(geometry: SceneGeometry, angle: float, offset: float, cell: float, flatness: float,
                  inset: float | None, dropped: Counter, seed: int = 0, min_points: int = 30,
                  neighbours: int = 12) -> list[Region]:
    """Regions of a cloud or height map: normals by local PCA (cKDTree), region growing, then splitting.

    Each grown region is split into the planes it merged
    (:func:`clamber.surfaces.split.split_region`: points within ``flatness``
    of their plane, or :data:`NOISE_FACTOR` times the median noise of the
    region's averaged points (:func:`voxel_average`) where that is larger, so that a noisy single plane is
    not split but two planes a crease apart are). A piece split off that is
    smaller than :data:`FRAGMENT_AREA` is dropped (counted in ``dropped``):
    it is the strip along a crease, its plane a mixture of both sides (it is
    returned with ``contact=False``, for the obstacle mesh). The
    boundaries between planes are then settled on their creases
    (:func:`clamber.surfaces.split.settle`). The
    outline is the union of the occupied ``cell`` squares, closed, then moved
    ``inset`` inwards (default: one cell, as far as a sampled edge can lie
    outside the true one).
    """
    from clamber.surfaces.grid import grid_graph
    from clamber.surfaces.split import crossing_pairs, settle, split_region

    points, normals = geometry.points, geometry.normals
    if geometry.grid is None:
        progress(f"{len(points)} points: averaged in {cell:g} m voxels", len(points))
        points, normals, noise = voxel_average(points, normals, cell)
        normals, pairs, cell = cloud_graph(points, normals, geometry.viewpoint, cell, neighbours)
        progress("growing planar regions", len(points))
        gap = points[pairs[:, 1]] - points[pairs[:, 0]]
        distance = np.abs(np.einsum("ij,ij->i", gap, normals[pairs[:, 0]]))
        grown_pairs = agreeing(pairs, normals, distance, np.zeros(len(pairs)), angle, offset)
        labels = components(len(points), grown_pairs)
        pair_order = np.argsort(labels[grown_pairs[:, 0]], kind="stable")
        pair_labels = labels[grown_pairs[pair_order, 0]]

        def region_pairs(label: int, members: np.ndarray) -> np.ndarray:
            first, last = np.searchsorted(pair_labels, [label, label + 1])
            return grown_pairs[pair_order[first:last]]

        def crossing(owner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return crossing_pairs(pairs, owner)
    else:
        rows, cols = geometry.grid
        progress(f"{rows} x {cols} cells: normals from the height gradient", rows * cols)
        normals, graph = grid_graph(points, geometry.grid, angle, offset)
        progress("growing planar regions", rows * cols)
        labels = graph.labels()
        noise = np.zeros(len(points))

        def region_pairs(label: int, members: np.ndarray) -> np.ndarray:
            return graph.pairs(members)
        crossing = graph.crossing
    inset = cell if inset is None else inset
    rng = np.random.default_rng(seed)
    parts: list[tuple[np.ndarray, bool]] = []   # the points of each plane, and whether it was split off
    for grown in groups(labels):
        if len(grown) < min_points:
            continue
        noisy = noise[grown][np.isfinite(noise[grown])]
        bound = max(flatness, NOISE_FACTOR * float(np.median(noisy)) if len(noisy) else 0.0)
        found = split_region(points, normals, grown, functools.partial(region_pairs, int(labels[grown[0]]), grown),
                             bound, angle, min_points, rng)
        split = len(found) > 1 or (len(found) == 1 and len(found[0]) < len(grown))
        parts.extend((members, split) for members in found)
    settled = settle(points, normals, [members for members, _ in parts], crossing, angle)
    regions = []
    for members, (_, split) in zip(settled, parts):
        if len(members) < min_points:
            continue
        normal, plane_offset, centre = fit_plane(points[members], normals[members].mean(axis=0))
        u, v = plane_frame(normal, centre)
        local_xy = np.column_stack([(points[members] - centre) @ u, (points[members] - centre) @ v])
        closed = cell_outline(local_xy, cell).buffer(CLOSING * cell, join_style="mitre").buffer(
            -CLOSING * cell, join_style="mitre")
        if split and closed.area < FRAGMENT_AREA:
            dropped[f"split off a merged region, smaller than {FRAGMENT_AREA:g} m^2 (a crease)"] += 1
            regions.append(Region(normal, plane_offset, centre, u, v, shapely.Polygon(), closed, contact=False))
            continue
        outline = closed.buffer(-inset, join_style="mitre").simplify(cell * 0.5)
        regions.append(Region(normal, plane_offset, centre, u, v, outline, closed))
    return regions
