"""Collisions of the end-effector link boxes (python-fcl): check ``collision``.

The link box of each contact (``robot.end_effectors[ee].link_box`` standing on
the footprint) touches no other surface, no obstacle (a box, or a mesh
obstacle's triangles — or its inside, when the mesh is closed) and no other
link box.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from clamber.model.collision import mesh_model, solid_contains
from clamber.model.geometry import FloatArray, quaternion_to_matrix
from clamber.model.robot import RobotModel
from clamber.model.types import Contact, Environment, Stance
from clamber.validate.report import ValidationReport
from clamber.validate.structure import PlanStance

COLLISION_MARGIN = 0.005                 # m, link boxes start this far above their footprint


@dataclass(frozen=True)
class LinkCollision:
    """An end effector's link box touching something it must not.

    ``kind`` is ``surface`` (``other`` = surface index), ``obstacle`` (box
    obstacle index), ``mesh`` (a mesh obstacle's index in the document's
    ``obstacles`` list) or ``link`` (the other end effector's name).
    """

    end_effector: str
    kind: str
    other: int | str

    def describe(self) -> str:
        if self.kind == "mesh":
            return f"link box touches mesh obstacle obstacles[{self.other}]"
        what = {"surface": "surface", "obstacle": "obstacle", "link": "the link box of"}[self.kind]
        return f"link box touches {what} {self.other}"


def _link_box_object(contact: Contact, link_box: Sequence[float], margin: float) -> Any:
    import fcl

    lx, ly, lz = (float(v) for v in link_box)
    height = max(lz - margin, 1e-4)
    centre = contact.position + contact.rotation @ np.array([0.0, 0.0, margin + height / 2.0])
    return fcl.CollisionObject(fcl.Box(lx, ly, height), fcl.Transform(contact.rotation, centre))


def _surface_object(vertices: FloatArray) -> Any:
    import fcl

    vertices = np.asarray(vertices, dtype=float)
    triangles = np.array([[0, i, i + 1] for i in range(1, len(vertices) - 1)], dtype=np.int32)
    mesh = fcl.BVHModel()
    mesh.beginModel(len(vertices), len(triangles))
    mesh.addSubModel(vertices, triangles)
    mesh.endModel()
    return fcl.CollisionObject(mesh, fcl.Transform())


def _collide(a: Any, b: Any) -> bool:
    import fcl

    return fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()) > 0


def collision_scene(env: Environment) -> tuple[list[Any], list[Any], list[Any]]:
    """fcl objects of the environment's surfaces (triangle meshes), box obstacles, and mesh obstacles.

    The mesh obstacles are ``(document index, fcl object, triangle corners or None)``: the corners
    of a closed mesh, whose inside collides too.
    """
    import fcl

    surfaces = [_surface_object(s.vertices) for s in env.surfaces]
    obstacles = [fcl.CollisionObject(fcl.Box(*(float(v) for v in o.size)),
                                     fcl.Transform(quaternion_to_matrix(o.quaternion),
                                                   np.asarray(o.center, dtype=float)))
                 for o in env.obstacles]
    meshes = [(m.index, fcl.CollisionObject(mesh_model(m.vertices, m.triangles), fcl.Transform()),
               m.triangles_corners() if m.closed else None) for m in env.mesh_obstacles]
    return surfaces, obstacles, meshes


def link_collisions(stance: Stance, env: Environment, robot: RobotModel, margin: float = COLLISION_MARGIN,
                    scene: tuple[list[Any], list[Any], list[Any]] | None = None) -> list[LinkCollision]:
    """Collisions of the stance's end-effector link boxes (python-fcl).

    Each contact's link box (``robot.end_effectors[ee].link_box``: footprint
    length, width, height) stands on the footprint along the contact z axis,
    starting ``margin`` above it so that resting on a surface (its own or a
    coplanar neighbour) is no collision. It must not touch any surface other
    than its own, any obstacle, or another contact's link box. ``scene`` is
    :func:`collision_scene` of ``env``, to build it once for many stances.
    """
    boxes = {c.end_effector: _link_box_object(c, robot.end_effectors[c.end_effector].link_box, margin)
             for c in stance}
    surfaces, obstacles, meshes = scene if scene is not None else collision_scene(env)
    found: list[LinkCollision] = []
    names = list(boxes)
    for ee in names:
        own = stance[ee].surface
        for s, obj in enumerate(surfaces):
            if s != own and _collide(boxes[ee], obj):
                found.append(LinkCollision(ee, "surface", s))
        for o, obj in enumerate(obstacles):
            if _collide(boxes[ee], obj):
                found.append(LinkCollision(ee, "obstacle", o))
        for index, obj, solid in meshes:
            centre = boxes[ee].getTranslation()
            if _collide(boxes[ee], obj) or (solid is not None and solid_contains(solid, centre)):
                found.append(LinkCollision(ee, "mesh", index))
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if _collide(boxes[a], boxes[b]):
                found.append(LinkCollision(a, "link", b))
    return found


def check_collisions(stances: list[PlanStance], env: Environment, robot: RobotModel,
                      report: ValidationReport) -> None:
    scene = collision_scene(env)
    for i, parsed in enumerate(stances):
        contacts = {ee: pc.contact for ee, pc in parsed.items()
                    if 0 <= pc.contact.surface < len(env.surfaces)}
        if not contacts:
            continue
        report.count("collision", len(contacts))
        for hit in link_collisions(Stance(contacts), env, robot, scene=scene):
            report.add("collision", hit.describe(), stance=i, end_effector=hit.end_effector)


__all__ = ["COLLISION_MARGIN", "LinkCollision", "check_collisions", "collision_scene", "link_collisions"]
