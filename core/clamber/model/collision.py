"""Collision queries against the environment with python-fcl.

Each surface becomes a thin convex prism (the polygon extruded ``thickness``
below its plane, on the non-contact side); each obstacle an oriented box. A
query box collides when it overlaps any of them except the ignored surfaces
(an end effector resting on its own surface).
"""
from __future__ import annotations

from typing import Iterable

import fcl
import numpy as np

from clamber.model.geometry import FloatArray
from clamber.model.types import Environment, Surface

SURFACE_THICKNESS = 0.02


def _prism(surface: Surface, thickness: float) -> fcl.Convex:
    top = surface.vertices
    bottom = top - surface.normal * thickness
    vertices = np.vstack([top, bottom])
    n = len(top)
    faces = [n, *range(n - 1, -1, -1)]  # top face, outward normal = surface normal
    faces += [n, *range(n, 2 * n)]
    for i in range(n):
        j = (i + 1) % n
        faces += [4, i, j, n + j, n + i]
    return fcl.Convex(vertices, n + 2, np.array(faces, dtype=np.int32))


class CollisionWorld:
    """The environment's surfaces and obstacles as fcl objects, with a broad phase."""

    def __init__(self, environment: Environment, thickness: float = SURFACE_THICKNESS) -> None:
        self.objects: list[fcl.CollisionObject] = []
        self._geometries: list[object] = []
        self._geometry_owner: dict[int, int] = {}
        shapes = [(_prism(s, thickness), fcl.Transform(), s.index) for s in environment.surfaces]
        shapes += [(fcl.Box(*b.size), fcl.Transform(b.rotation, b.center), -1) for b in environment.obstacles]
        for geometry, transform, owner in shapes:
            self._geometries.append(geometry)
            self._geometry_owner[id(geometry)] = owner
            self.objects.append(fcl.CollisionObject(geometry, transform))
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self.manager.registerObjects(self.objects)
        self.manager.setup()

    def colliding(self, size: FloatArray, rotation: FloatArray, center: FloatArray) -> set[int]:
        """Indices of surfaces (−1 for obstacles) that a box of ``size`` (m) at the pose overlaps."""
        query = fcl.CollisionObject(fcl.Box(*size), fcl.Transform(rotation, center))
        request = fcl.CollisionRequest(num_max_contacts=len(self.objects), enable_contact=True)
        data = fcl.CollisionData(request, fcl.CollisionResult())
        self.manager.collide(query, data, fcl.defaultCollisionCallback)
        hit: set[int] = set()
        for contact in data.result.contacts:
            for geometry in (contact.o1, contact.o2):
                owner = self._geometry_owner.get(id(geometry))
                if owner is not None:
                    hit.add(owner)
        return hit

    def box_collides(self, size: FloatArray, rotation: FloatArray, center: FloatArray,
                     ignore: Iterable[int] = ()) -> bool:
        """Whether the box overlaps any surface or obstacle outside ``ignore``."""
        return bool(self.colliding(size, rotation, center) - set(ignore))


def link_box_pose(position: FloatArray, rotation: FloatArray, link_box: tuple[float, float, float],
                  clearance: float = 0.005) -> tuple[FloatArray, FloatArray]:
    """Size and centre (m) of an end-effector link box on its contact footprint.

    The box covers the footprint and spans from ``clearance`` above the contact
    to the link height (so resting on a coplanar neighbour is no collision);
    :func:`clamber.validate.link_collisions` uses the same convention.
    """
    height = max(link_box[2] - clearance, 1e-4)
    center = np.asarray(position) + rotation[:, 2] * (clearance + height / 2.0)
    return np.array([link_box[0], link_box[1], height]), center


def boxes_overlap(a: tuple[FloatArray, FloatArray, FloatArray], b: tuple[FloatArray, FloatArray, FloatArray]) -> bool:
    """Whether two boxes given as ``(size, rotation, centre)`` overlap."""
    objects = [fcl.CollisionObject(fcl.Box(*size), fcl.Transform(rotation, center)) for size, rotation, center in (a, b)]
    return fcl.collide(objects[0], objects[1], fcl.CollisionRequest(), fcl.CollisionResult()) > 0
