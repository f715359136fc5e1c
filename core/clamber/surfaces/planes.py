"""Planar regions of real geometry: mesh facets, region growing on clouds and height maps.

Every input ends as a graph whose nodes (triangles, points, cells) carry a
unit normal and whose edges join neighbours that agree in normal (within
``angle``) and plane offset (within ``offset``); the connected components are
the planar regions (region growing with a tolerance, as trimesh's coplanar
facets but also across noise). Each region gets its best-fit plane and its
outline as a shapely polygon in that plane's frame.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.affinity
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from clamber.interfaces.surface_source import SceneGeometry

PROGRESS_SIZE = 200_000   # inputs at least this large report progress on stderr


@dataclass(frozen=True)
class Region:
    """A planar region: plane ``normal · p = offset``, frame ``origin + u x + v y``, outline in (x, y)."""

    normal: np.ndarray
    offset: float
    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    outline: shapely.Geometry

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


def components(count: int, pairs: np.ndarray, normals: np.ndarray, offsets_i: np.ndarray,
               offsets_j: np.ndarray, angle: float, offset: float) -> np.ndarray:
    """Connected components over the pairs that agree in normal and offset (region growing)."""
    keep = (np.einsum("ij,ij->i", normals[pairs[:, 0]], normals[pairs[:, 1]]) >= math.cos(angle)) \
        & (np.abs(offsets_i - offsets_j) <= offset)
    pairs = pairs[keep]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(count, count))
    return connected_components(graph, directed=False)[1]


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
    labels = components(len(normals), pairs, normals, offsets[pairs[:, 0]], offsets[pairs[:, 1]], angle, offset)
    regions = []
    order = np.argsort(labels, kind="stable")
    splits = np.flatnonzero(np.diff(labels[order])) + 1
    for faces in np.split(order, splits):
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
    boxes = []
    for i, column in enumerate(occupied):   # runs along the second axis, one row at a time
        edges = np.flatnonzero(np.diff(np.concatenate([[0], column.astype(np.int8), [0]])))
        for start, stop in edges.reshape(-1, 2):
            boxes.append(shapely.box(i, start, i + 1, stop))
    base = np.floor((xy / cell).min(axis=0))
    union = shapely.union_all(boxes)
    return shapely.affinity.scale(shapely.affinity.translate(union, base[0], base[1]), cell, cell,
                                  origin=(0, 0))


def voxel_average(points: np.ndarray, normals: np.ndarray | None,
                  size: float) -> tuple[np.ndarray, np.ndarray | None]:
    """One point per occupied ``size`` voxel, the mean of its points (noise averaged, density bounded)."""
    keys = np.floor(points / size).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()

    def mean(values: np.ndarray) -> np.ndarray:
        sums = np.zeros((len(counts), 3))
        np.add.at(sums, inverse, values)
        return sums / counts[:, None]
    return mean(points), (None if normals is None else mean(normals))


def cloud_graph(points: np.ndarray, normals: np.ndarray | None, viewpoint: np.ndarray | None, cell: float,
                neighbours: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Normals by local PCA over the ``neighbours`` nearest points, the k-NN pairs, the outline cell."""
    count = len(points)
    progress(f"{count} points: normals by local PCA", count)
    spacing, near = cKDTree(points).query(points, k=min(neighbours, count))
    cell = max(cell, 2.0 * float(np.median(spacing[:, 1])))   # an occupancy cell holds points
    if normals is None:
        local = points[near] - points[near].mean(axis=1, keepdims=True)
        normals = np.linalg.eigh(np.einsum("nki,nkj->nij", local, local))[1][:, :, 0]
        toward = (viewpoint if viewpoint is not None
                  else np.array([*points[:, :2].mean(axis=0), points[:, 2].max() + 10.0]))
        flip = np.einsum("ij,ij->i", normals, toward - points) < 0
        flip |= normals[:, 2] < -0.5   # a ground patch faces up whatever the sensor saw
        normals = np.where(flip[:, None], -normals, normals)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    pairs = np.column_stack([np.repeat(np.arange(count), near.shape[1] - 1), near[:, 1:].ravel()])
    return normals, pairs, cell


def grid_graph(points: np.ndarray, grid: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """A height map's cell normals (central differences of the heights) and its 4-neighbour pairs."""
    rows, cols = grid
    progress(f"{rows} x {cols} cells: normals from the height gradient", rows * cols)
    z = points[:, 2].reshape(rows, cols)
    step_x, step_y = points[1, 0] - points[0, 0], points[cols, 1] - points[0, 1]
    dz_dy, dz_dx = np.gradient(z, step_y, step_x)
    normals = np.stack([-dz_dx, -dz_dy, np.ones_like(z)], axis=-1).reshape(-1, 3)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    index = np.arange(rows * cols).reshape(rows, cols)
    pairs = np.concatenate([np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()]),
                            np.column_stack([index[:-1, :].ravel(), index[1:, :].ravel()])])
    return normals, pairs


def point_regions(geometry: SceneGeometry, angle: float, offset: float, cell: float,
                  min_points: int = 30, neighbours: int = 12) -> list[Region]:
    """Regions of a cloud or height map: normals by local PCA (cKDTree), then region growing."""
    points, normals = geometry.points, geometry.normals
    if geometry.grid is None:
        progress(f"{len(points)} points: averaged in {cell:g} m voxels", len(points))
        points, normals = voxel_average(points, normals, cell)
        normals, pairs, cell = cloud_graph(points, normals, geometry.viewpoint, cell, neighbours)
    else:
        normals, pairs = grid_graph(points, geometry.grid)
    count = len(points)
    progress("growing planar regions", count)
    gap = points[pairs[:, 1]] - points[pairs[:, 0]]
    distance = np.abs(np.einsum("ij,ij->i", gap, normals[pairs[:, 0]]))
    labels = components(count, pairs, normals, distance, np.zeros(len(pairs)), angle, offset)
    order = np.argsort(labels, kind="stable")
    splits = np.flatnonzero(np.diff(labels[order])) + 1
    regions = []
    for members in np.split(order, splits):
        if len(members) < min_points:
            continue
        normal, plane_offset, centre = fit_plane(points[members], normals[members].mean(axis=0))
        u, v = plane_frame(normal, centre)
        local_xy = np.column_stack([(points[members] - centre) @ u, (points[members] - centre) @ v])
        outline = cell_outline(local_xy, cell).buffer(cell, join_style="mitre").buffer(
            -cell, join_style="mitre").simplify(cell * 0.5)
        regions.append(Region(normal, plane_offset, centre, u, v, outline))
    return regions
