"""Collision queries against the environment with python-fcl, batched behind a NumPy separating-axis filter.

Each surface becomes a thin convex prism (the polygon extruded ``thickness``
below its plane, on the non-contact side); each obstacle an oriented box. A
query box collides when it overlaps any of them except the ignored surfaces
(an end effector resting on its own surface).

The fcl objects of the environment are built once per problem
(:class:`CollisionWorld`), and one query box per size is reused, its transform
updated. A batch of query boxes is first tested in NumPy against every object:
a pair is *separated* when their axis-aligned boxes are apart, or when all
corners of the query lie beyond one face plane of the object, or all vertices
of the object beyond one face of the query (separating-axis theorem restricted
to face normals: each is a sufficient condition). Only the pairs that none of
these separates by more than :data:`SEPARATION_MARGIN` go to fcl's boolean
narrow phase (contact generation off), so the verdict is fcl's for every pair
that could touch.

A mesh obstacle (SPEC §1 extension) is its fcl bounding-volume hierarchy of
triangles behind an axis-aligned-box filter; a closed one is solid (a box
inside it, touching no triangle, collides too: :func:`solid_contains`).
"""
from __future__ import annotations

from typing import Iterable

import fcl
import numpy as np

from clamber.model.geometry import FloatArray
from clamber.model.types import Environment, Surface

SURFACE_THICKNESS = 0.02
SEPARATION_MARGIN = 1e-4
"""m: pairs the NumPy filter separates by less than this are left to fcl (well above fcl's GJK tolerance)."""

_BOX_SIGNS = np.array([[sx, sy, sz] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)])
_FAR = 1e300


def _prism_vertices(surface: Surface, thickness: float) -> FloatArray:
    top = surface.vertices
    return np.vstack([top, top - surface.normal * thickness])


def _prism(surface: Surface, thickness: float) -> fcl.Convex:
    vertices = _prism_vertices(surface, thickness)
    n = len(surface.vertices)
    faces = [n, *range(n - 1, -1, -1)]  # top face, outward normal = surface normal
    faces += [n, *range(n, 2 * n)]
    for i in range(n):
        j = (i + 1) % n
        faces += [4, i, j, n + j, n + i]
    return fcl.Convex(vertices, n + 2, np.array(faces, dtype=np.int32))


def _prism_planes(surface: Surface, thickness: float) -> FloatArray:
    """Outward face planes ``(normal, offset)`` (k×4) of a surface prism: ``normal·x <= offset`` inside."""
    top, normal = surface.vertices, surface.normal
    edges = np.roll(top, -1, axis=0) - top
    sides = np.cross(edges, normal)
    sides /= np.linalg.norm(sides, axis=1, keepdims=True)
    normals = np.vstack([normal, -normal, sides])
    offsets = np.concatenate([[normal @ top[0], -normal @ (top[0] - normal * thickness)],
                              np.einsum("ij,ij->i", sides, top)])
    return np.column_stack([normals, offsets])


def box_corners(sizes: FloatArray, rotations: FloatArray, centers: FloatArray) -> FloatArray:
    """Corners (n×8×3, m) of boxes of full ``sizes`` (n×3) at ``rotations`` (n×3×3), ``centers`` (n×3)."""
    local = _BOX_SIGNS[None] * (0.5 * sizes)[:, None, :]
    return centers[:, None, :] + local @ np.transpose(rotations, (0, 2, 1))


def _box_planes(size: FloatArray, rotation: FloatArray, center: FloatArray) -> FloatArray:
    axes = rotation.T
    half = 0.5 * np.asarray(size, dtype=float)
    normals = np.vstack([axes, -axes])
    offsets = np.concatenate([axes @ center + half, -(axes @ center) + half])
    return np.column_stack([normals, offsets])


def _beyond_query_faces(vertices: FloatArray, rotations: FloatArray, centers: FloatArray, half: FloatArray,
                        margin: float) -> np.ndarray:
    """Whether all ``vertices`` (p×v×3) of each pair lie beyond one face of its query box (p, bool)."""
    projected = np.einsum("pvj,pjk->pvk", vertices - centers[:, None, :], rotations)   # query-frame coordinates
    return ((projected.min(axis=1) > half + margin) | (projected.max(axis=1) < -half - margin)).any(axis=1)


class CollisionWorld:
    """The environment's surfaces and obstacles as fcl objects, with a NumPy broad phase (see the module)."""

    def __init__(self, environment: Environment, thickness: float = SURFACE_THICKNESS) -> None:
        self.objects: list[fcl.CollisionObject] = []
        self._geometries: list[object] = []     # fcl keeps no reference to the python geometry
        vertices, planes, owners = [], [], []
        for s in environment.surfaces:
            self._geometries.append(_prism(s, thickness))
            self.objects.append(fcl.CollisionObject(self._geometries[-1], fcl.Transform()))
            vertices.append(_prism_vertices(s, thickness))
            planes.append(_prism_planes(s, thickness))
            owners.append(s.index)
        for b in environment.obstacles:
            size, rotation, center = np.asarray(b.size, dtype=float), b.rotation, np.asarray(b.center, dtype=float)
            self._geometries.append(fcl.Box(*size))
            self.objects.append(fcl.CollisionObject(self._geometries[-1], fcl.Transform(rotation, center)))
            vertices.append(box_corners(size[None], rotation[None], center[None])[0])
            planes.append(_box_planes(size, rotation, center))
            owners.append(-1)
        count = len(self.objects)
        most_vertices = max((len(v) for v in vertices), default=1)
        most_planes = max((len(p) for p in planes), default=1)
        self.owners = np.array(owners, dtype=np.int64)
        self.vertices = np.zeros((count, most_vertices, 3))
        self.planes = np.zeros((count, most_planes, 4))
        self.planes[:, :, 3] = _FAR          # padding planes separate nothing
        for j, (v, p) in enumerate(zip(vertices, planes)):
            self.vertices[j] = v[0]            # padding repeats a vertex: extremes unchanged
            self.vertices[j, :len(v)] = v
            self.planes[j, :len(p)] = p
        self.lower = np.array([v.min(axis=0) for v in vertices]).reshape(count, 3)
        self.upper = np.array([v.max(axis=0) for v in vertices]).reshape(count, 3)
        self._queries: dict[tuple[float, ...], fcl.CollisionObject] = {}
        self.narrow_phase_calls = 0
        # mesh obstacles (never an end effector's own surface): an AABB filter each, then fcl on the triangles
        self.mesh_objects = [fcl.CollisionObject(mesh_model(m.vertices, m.triangles), fcl.Transform())
                             for m in environment.mesh_obstacles]
        self.mesh_lower = np.array([m.lower for m in environment.mesh_obstacles]).reshape(-1, 3)
        self.mesh_solids = [m.triangles_corners() if m.closed else None for m in environment.mesh_obstacles]
        self.mesh_upper = np.array([m.upper for m in environment.mesh_obstacles]).reshape(-1, 3)

    def _query(self, size: FloatArray) -> fcl.CollisionObject:
        """The reusable fcl query box of ``size`` (m)."""
        key = tuple(float(v) for v in size)
        query = self._queries.get(key)
        if query is None:
            query = self._queries[key] = fcl.CollisionObject(fcl.Box(*key), fcl.Transform())
        return query

    def boxes_collide(self, sizes: FloatArray, rotations: FloatArray, centers: FloatArray,
                      ignore: FloatArray | None = None) -> np.ndarray:
        """Whether each box overlaps any surface or obstacle other than its ignored surface.

        Parameters
        ----------
        sizes, rotations, centers
            Full sizes (n×3, m), ``R_world_box`` (n×3×3) and centres (n×3, m).
        ignore
            Surface index per box (n,) that it may touch (its own surface); −1 or None for none.

        Returns
        -------
        ndarray (n,) of bool
        """
        centers = np.asarray(centers, dtype=float).reshape(-1, 3)
        allowed = None if ignore is None else \
            self.owners[None, :] != np.asarray(ignore, dtype=np.int64).reshape(-1, 1)
        return self._collide(sizes, rotations, centers, allowed)

    def box_collides(self, size: FloatArray, rotation: FloatArray, center: FloatArray,
                     ignore: Iterable[int] = ()) -> bool:
        """Whether one box overlaps any surface or obstacle outside ``ignore``."""
        allowed = ~np.isin(self.owners, list(ignore))[None, :]
        return bool(self._collide(size, rotation, center, allowed)[0])

    def _collide(self, sizes: FloatArray, rotations: FloatArray, centers: FloatArray,
                 allowed: np.ndarray | None) -> np.ndarray:
        """:meth:`boxes_collide` with ``allowed`` (n×objects or 1×objects, bool) the objects each box is tested on."""
        sizes = np.asarray(sizes, dtype=float).reshape(-1, 3)
        rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
        centers = np.asarray(centers, dtype=float).reshape(-1, 3)
        hit = np.zeros(len(sizes), dtype=bool)
        if len(sizes) == 0 or not (self.objects or self.mesh_objects):
            return hit
        corners = box_corners(sizes, rotations, centers)
        margin = SEPARATION_MARGIN
        if self.mesh_objects:
            self._collide_meshes(sizes, rotations, centers, corners, hit)
        if not self.objects:
            return hit
        near = ((corners.min(axis=1)[:, None, :] <= self.upper[None] + margin)
                & (corners.max(axis=1)[:, None, :] >= self.lower[None] - margin)).all(axis=2)
        if allowed is not None:
            near &= allowed
        rows, cols = np.nonzero(near)
        if len(rows) == 0:
            return hit
        planes = self.planes[cols]                                          # (p, f, 4)
        reach = np.einsum("pcj,pfj->pfc", corners[rows], planes[:, :, :3]).min(axis=2) - planes[:, :, 3]
        open_pairs = ~(reach > margin).any(axis=1)
        rows, cols = rows[open_pairs], cols[open_pairs]
        if len(rows):
            open_pairs = ~_beyond_query_faces(self.vertices[cols], rotations[rows], centers[rows],
                                              0.5 * sizes[rows], margin)
            rows, cols = rows[open_pairs], cols[open_pairs]
        request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
        for i, j in zip(rows.tolist(), cols.tolist()):
            if hit[i]:
                continue
            query = self._query(sizes[i])
            query.setTransform(fcl.Transform(rotations[i], centers[i]))
            self.narrow_phase_calls += 1
            hit[i] = fcl.collide(query, self.objects[j], request, fcl.CollisionResult()) > 0
        return hit

    def _collide_meshes(self, sizes: FloatArray, rotations: FloatArray, centers: FloatArray,
                        corners: FloatArray, hit: np.ndarray) -> None:
        """Mark in ``hit`` the boxes overlapping a mesh obstacle: AABB filter, then fcl against its triangles."""
        margin = SEPARATION_MARGIN
        near = ((corners.min(axis=1)[:, None, :] <= self.mesh_upper[None] + margin)
                & (corners.max(axis=1)[:, None, :] >= self.mesh_lower[None] - margin)).all(axis=2)
        request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
        for i, j in zip(*(k.tolist() for k in np.nonzero(near))):
            if hit[i]:
                continue
            query = self._query(sizes[i])
            query.setTransform(fcl.Transform(rotations[i], centers[i]))
            self.narrow_phase_calls += 1
            hit[i] = fcl.collide(query, self.mesh_objects[j], request, fcl.CollisionResult()) > 0 or (
                self.mesh_solids[j] is not None
                and bool(np.all((self.mesh_lower[j] <= centers[i]) & (centers[i] <= self.mesh_upper[j])))
                and solid_contains(self.mesh_solids[j], centers[i]))


_RAY = np.array([0.2113248654, 0.5773502692, 0.7886751346])   # a generic direction: no edge or vertex on it


def solid_contains(corners: FloatArray, point: FloatArray) -> bool:
    """Whether ``point`` lies inside the closed triangle mesh of ``corners`` (t×3×3): an odd ray-crossing count.

    fcl's mesh queries test the triangles only, so a box wholly inside a
    closed mesh obstacle touches none of them; its centre is inside instead.
    """
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    e1, e2 = b - a, c - a
    p = np.cross(_RAY, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-15
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    t = np.asarray(point, dtype=float) - a
    u = np.einsum("ij,ij->i", t, p) * inv
    q = np.cross(t, e1)
    v = (q @ _RAY) * inv
    distance = np.einsum("ij,ij->i", e2, q) * inv
    crossings = ok & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0) & (distance > 0.0)
    return bool(int(crossings.sum()) % 2)


def mesh_model(vertices: FloatArray, triangles: np.ndarray) -> fcl.BVHModel:
    """The fcl bounding-volume hierarchy of a triangle mesh (a mesh obstacle's actual triangles)."""
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(triangles))
    model.addSubModel(np.asarray(vertices, dtype=float), np.asarray(triangles, dtype=np.int32))
    model.endModel()
    return model


def link_box_pose(position: FloatArray, rotation: FloatArray, link_box: tuple[float, float, float],
                  clearance: float = 0.005) -> tuple[FloatArray, FloatArray]:
    """Size and centre (m) of an end-effector link box on its contact footprint.

    The box covers the footprint and spans from ``clearance`` above the contact
    to the link height (so resting on a coplanar neighbour is no collision);
    :func:`clamber.validate.link_collisions` uses the same convention.
    ``position`` (…×3) and ``rotation`` (…×3×3) may be batches.
    """
    height = max(link_box[2] - clearance, 1e-4)
    rotation = np.asarray(rotation, dtype=float)
    center = np.asarray(position) + rotation[..., :, 2] * (clearance + height / 2.0)
    return np.array([link_box[0], link_box[1], height]), center


def boxes_overlap(sizes_a: FloatArray, rotations_a: FloatArray, centers_a: FloatArray,
                  sizes_b: FloatArray, rotations_b: FloatArray, centers_b: FloatArray,
                  queries: dict | None = None) -> np.ndarray:
    """Whether box ``a[i]`` overlaps box ``b[i]``, for n pairs of boxes (full sizes n×3, rotations n×3×3, centres n×3).

    Pairs that one of the six face axes separates by more than :data:`SEPARATION_MARGIN`
    are apart; the others are decided by fcl (boolean query), with reusable fcl
    boxes kept in ``queries`` (a dict the caller holds across calls) when given.
    """
    sizes_a, sizes_b = (np.asarray(s, dtype=float).reshape(-1, 3) for s in (sizes_a, sizes_b))
    rotations_a, rotations_b = (np.asarray(r, dtype=float).reshape(-1, 3, 3) for r in (rotations_a, rotations_b))
    centers_a, centers_b = (np.asarray(c, dtype=float).reshape(-1, 3) for c in (centers_a, centers_b))
    overlap = np.zeros(len(sizes_a), dtype=bool)
    if len(overlap) == 0:
        return overlap
    corners_a = box_corners(sizes_a, rotations_a, centers_a)
    corners_b = box_corners(sizes_b, rotations_b, centers_b)
    apart = (_beyond_query_faces(corners_b, rotations_a, centers_a, 0.5 * sizes_a, SEPARATION_MARGIN)
             | _beyond_query_faces(corners_a, rotations_b, centers_b, 0.5 * sizes_b, SEPARATION_MARGIN))
    queries = {} if queries is None else queries
    request = fcl.CollisionRequest()
    for i in np.flatnonzero(~apart).tolist():
        objects = []
        for slot, (size, rotation, center) in enumerate(((sizes_a[i], rotations_a[i], centers_a[i]),
                                                         (sizes_b[i], rotations_b[i], centers_b[i]))):
            key = (slot, *(float(v) for v in size))
            if key not in queries:
                queries[key] = fcl.CollisionObject(fcl.Box(*key[1:]), fcl.Transform())
            queries[key].setTransform(fcl.Transform(rotation, center))
            objects.append(queries[key])
        overlap[i] = fcl.collide(objects[0], objects[1], request, fcl.CollisionResult()) > 0
    return overlap
