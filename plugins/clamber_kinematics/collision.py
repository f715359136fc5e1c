"""Self- and environment-collision queries of a whole-body configuration (pinocchio + coal).

Two broad-phase managers (coal dynamic AABB trees) share one forward
kinematics pass:

* self: the convex hulls of the robot's collision meshes (each hand merged into
  one, :func:`robot_hulls`) with the pairs of :class:`~clamber_kinematics.model.Body`
  (all pairs minus the SRDF's disabled ones), a fast broad test; a collision
  of hulls is confirmed on the meshes themselves;
* environment: the same hulls against every
  surface (the polygon extruded ``thickness`` below its plane, as in
  :mod:`clamber.model.collision`) and every obstacle box.

The end-effector bodies (the geometry on the joint subtree of each end
effector's frame: the foot, the wrist and gripper) may sink ``clearance`` into
surfaces: a foot resting on its surface, or on a coplanar neighbour, touches it.
"""
from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from clamber.model.collision import SURFACE_THICKNESS
from clamber.model.types import Environment
from clamber_kinematics.model import Body

#: how far (m) a hull lies inside its 26-DOP
DOP_MARGIN = 1e-4
#: hull pairs whose DOPs are closer than this (m) in the reference posture are tested on the hulls at once
TIGHT_DISTANCE = 0.05
#: the 26 directions of a 26-DOP (faces, edges and corners of a cube)
_DOP_DIRECTIONS = np.array([d / np.linalg.norm(d) for d in
                            (np.array([x, y, z], dtype=float) for x in (-1, 0, 1) for y in (-1, 0, 1)
                             for z in (-1, 0, 1)) if d.any()])


def _convex(points: np.ndarray) -> Any:
    import coal

    vertices = coal.StdVec_Vec3s()
    for p in np.asarray(points, dtype=float):
        vertices.append(np.array(p))
    return coal.Convex.convexHull(vertices, False, "")


def _hull_of(geometry: Any) -> Any:
    """Convex hull of a mesh (coal BVH); primitives are kept (they are convex)."""
    if hasattr(geometry, "buildConvexHull"):
        if geometry.convex is None:
            geometry.buildConvexHull(True, "Qt")
        return geometry.convex
    return geometry


def _local_points(geometry: Any) -> np.ndarray:
    """Points whose convex hull is the geometry (mesh vertices; sampled primitives), in its own frame."""
    kind = type(geometry).__name__
    if hasattr(geometry, "vertices"):
        return np.asarray(geometry.vertices(), dtype=float)
    if kind == "Cylinder":
        a = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
        r, h = geometry.radius, geometry.halfLength
        return np.vstack([np.c_[r * np.cos(a), r * np.sin(a), np.full_like(a, z)] for z in (-h, h)])
    if kind == "Box":
        half = np.asarray(geometry.halfSide, dtype=float)
        return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * half
    if kind == "Sphere":
        r = geometry.radius
        return np.vstack([np.eye(3) * r, -np.eye(3) * r])
    raise TypeError(f"no points for a {kind}")


def bounding_dop(points: np.ndarray, margin: float = DOP_MARGIN) -> np.ndarray:
    """Vertices of the 26-DOP holding ``points`` (n×3) ``margin`` inside: the intersection of the
    26 half-spaces ``d·(x − c) ≤ max_p d·(p − c) + margin`` (``c`` the centroid)."""
    from scipy.spatial import HalfspaceIntersection

    points = np.asarray(points, dtype=float)
    centre = points.mean(axis=0)
    bounds = ((points - centre) @ _DOP_DIRECTIONS.T).max(axis=0) + margin
    halfspaces = np.c_[_DOP_DIRECTIONS, -bounds]
    return np.asarray(HalfspaceIntersection(halfspaces, np.zeros(3)).intersections) + centre


def _geometry_points(geometry: Any) -> np.ndarray:
    """Points whose convex hull is a robot hull's geometry (its own frame)."""
    return np.asarray(geometry.points(), dtype=float) if hasattr(geometry, "points") else _local_points(geometry)


def robot_hulls(body: Body) -> tuple[list[Any], dict[int, int], dict[int, str]]:
    """The robot's collision bodies as convex hulls, each hand merged into one.

    The geometry of a hand (every collision body on the joint subtree of its
    frame: wrist, force sensor, gripper, fingers) becomes the convex hull of
    their vertices in the reference posture, attached to the frame's joint;
    the joints below it (the gripper) are held still by the IK
    (:class:`~clamber_kinematics.ik.WholeBodyIK`). Pairs inside a hand are never checked anyway.

    Returns
    -------
    The ``pinocchio.GeometryObject`` list, the map from original geometry index to
    hull index, and the end effector owning each merged hull.
    """
    import pinocchio as pin

    model, geometry = body.model, body.geometry
    data = model.createData()
    gdata = pin.GeometryData(geometry)
    pin.forwardKinematics(model, data, body.reference)
    pin.updateGeometryPlacements(model, data, geometry, gdata)
    objects: list[Any] = []
    index: dict[int, int] = {}
    owner: dict[int, str] = {}
    merged: set[int] = set()
    for ee in body.end_effectors.values():
        members = list(ee.distal_geometries)
        if len(members) < 2:
            continue
        joint = int(model.frames[ee.frame_id].parentJoint)
        joint_pose = data.oMi[joint]
        points = []
        for i in members:
            placement = gdata.oMg[i]
            world = _local_points(geometry.geometryObjects[i].geometry) @ placement.rotation.T + placement.translation
            points.append((world - joint_pose.translation) @ joint_pose.rotation)
        owner[len(objects)] = ee.name
        for i in members:
            index[i] = len(objects)
        merged.update(members)
        objects.append(pin.GeometryObject(f"{ee.name}_hull", joint, int(ee.frame_id), pin.SE3.Identity(),
                                          _convex(np.vstack(points))))
    for i, g in enumerate(geometry.geometryObjects):
        if i in merged:
            continue
        index[i] = len(objects)
        objects.append(pin.GeometryObject(g.name, g.parentJoint, g.parentFrame, g.placement, _hull_of(g.geometry)))
    return objects, index, owner


class CollisionScene:
    """Collision queries for one robot in one environment.

    Parameters
    ----------
    body
        The robot.
    environment
        Surfaces (thin prisms) and obstacles (boxes).
    clearance
        How deep (m) an end-effector body may sink into a surface or obstacle.
    thickness
        Surface prism thickness (m).
    """

    def __init__(self, body: Body, environment: Environment, clearance: float = 0.005,
                 thickness: float = SURFACE_THICKNESS) -> None:
        import coal
        import pinocchio as pin

        self.pin = pin
        self.body = body
        self.model = body.model
        self.data = body.model.createData()
        objects, index, _ = robot_hulls(body)
        self.n_robot = len(objects)
        hulls = pin.GeometryModel()
        for obj in objects:
            hulls.addGeometryObject(obj)
        pairs = {tuple(sorted((index[p.first], index[p.second]))) for p in body.geometry.collisionPairs}
        for first, second in sorted(pairs):
            if first != second:
                hulls.addCollisionPair(pin.CollisionPair(first, second))
        # hulls are conservative: drop the pairs they make touch in the reference posture
        probe = pin.GeometryData(hulls)
        pin.computeCollisions(self.model, self.data, hulls, probe, body.reference, False)
        touching = [(p.first, p.second) for k, p in enumerate(hulls.collisionPairs)
                    if probe.collisionResults[k].isCollision()]
        for first, second in touching:
            hulls.removeCollisionPair(pin.CollisionPair(first, second))
        self.self_geometry = hulls
        self.self_data = pin.GeometryData(hulls)
        self._tight, self._dops = self._first_stage(hulls, body.reference)
        self._tight_data = pin.GeometryData(self._tight)
        self._meshes = body.geometry
        self._mesh_data = pin.GeometryData(body.geometry)
        env = pin.GeometryModel()
        for obj in objects:
            env.addGeometryObject(obj)
        self.owners: list[int] = []          # surface index, or -1 - obstacle index
        for s in environment.surfaces:
            prism = np.vstack([s.vertices, s.vertices - s.normal * thickness])
            env.addGeometryObject(pin.GeometryObject(f"surface_{s.index}", 0, 0, pin.SE3.Identity(),
                                                     _convex(prism)))
            self.owners.append(s.index)
        for k, box in enumerate(environment.obstacles):
            placement = pin.SE3(np.asarray(box.rotation, dtype=float), np.asarray(box.center, dtype=float))
            env.addGeometryObject(pin.GeometryObject(f"obstacle_{k}", 0, 0, placement, coal.Box(*box.size)))
            self.owners.append(-1 - k)
        for m, mesh in enumerate(environment.mesh_obstacles):   # SPEC §1 extension: the triangles (coal BVH)
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(len(mesh.triangles), len(mesh.vertices))
            bvh.addVertices(np.asarray(mesh.vertices, dtype=float))
            bvh.addTriangles(np.asarray(mesh.triangles, dtype=np.int64))
            bvh.endModel()
            env.addGeometryObject(pin.GeometryObject(f"mesh_obstacle_{mesh.index}", 0, 0, pin.SE3.Identity(), bvh))
            self.owners.append(-1 - len(environment.obstacles) - m)    # after the boxes
        self.distal = {ee.name: sorted({index[i] for i in ee.distal_geometries})
                       for ee in body.end_effectors.values()}
        distal = {i for members in self.distal.values() for i in members}
        for i in range(self.n_robot):
            for j in range(self.n_robot, env.ngeoms):
                env.addCollisionPair(pin.CollisionPair(i, j))
        self.env_geometry = env
        self.env_data = pin.GeometryData(env)
        for k, pair in enumerate(env.collisionPairs):
            if pair.first in distal:
                self.env_data.collisionRequests[k].security_margin = -float(clearance)
        self.has_environment = env.ngeoms > self.n_robot
        self.root_frame = int(self.model.getFrameId(body.root_link))
        self._distal_frame = {i: body.end_effectors[ee].frame_id for ee, members in self.distal.items()
                              for i in members}
        self._self = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            self.model, self.self_geometry, self.self_data)
        self._env = (pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(self.model, env, self.env_data)
                     if self.has_environment else None)

    def _first_stage(self, hulls: Any, reference: np.ndarray) -> tuple[Any, Any]:
        """The self test's first stage: the tight hull pairs (a geometry model of the hulls with those
        pairs only) and a broad phase over the 26-DOPs of the hulls with the other pairs."""
        pin = self.pin
        dops = pin.GeometryModel()
        tight = pin.GeometryModel()
        for obj in hulls.geometryObjects:
            dops.addGeometryObject(pin.GeometryObject(f"{obj.name}_dop", obj.parentJoint, obj.parentFrame,
                                                      obj.placement, _convex(bounding_dop(_geometry_points(obj.geometry)))))
            tight.addGeometryObject(obj)
        pairs = [(p.first, p.second) for p in hulls.collisionPairs]
        for first, second in pairs:
            dops.addCollisionPair(pin.CollisionPair(first, second))
        probe = pin.GeometryData(dops)
        pin.computeDistances(self.model, self.data, dops, probe, reference)
        for k, (first, second) in enumerate(pairs):
            if probe.distanceResults[k].min_distance < TIGHT_DISTANCE:
                dops.removeCollisionPair(pin.CollisionPair(first, second))
                tight.addCollisionPair(pin.CollisionPair(first, second))
        # the manager holds references to its model and data: kept alive here
        self._dop_geometry, self._dop_data = dops, pin.GeometryData(dops)
        manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(self.model, dops, self._dop_data)
        return tight, manager

    def hulls_collide(self, q: np.ndarray) -> bool:
        """Whether any pair of self-collision hulls overlaps at ``q`` (see the module docstring).

        Exactly the answer of the hulls' broad phase: the tight pairs are tested on their hulls, and a
        configuration whose other pairs' DOPs all keep apart has those hulls apart.
        """
        pin = self.pin
        if pin.computeCollisions(self.model, self.data, self._tight, self._tight_data, q, True):
            return True
        if not pin.computeCollisions(self.model, self.data, self._dops, q, True):
            return False
        return bool(pin.computeCollisions(self.model, self.data, self._self, q, True))

    def self_collides(self, q: np.ndarray) -> bool:
        """Whether any self-collision pair overlaps at ``q``.

        The hulls (:meth:`hulls_collide`) answer "no" fast; a "yes" is confirmed on
        the collision meshes themselves, so that the hulls' conservatism (a chest
        hull bulging towards a tucked elbow) rejects nothing.
        """
        if not self.hulls_collide(q):
            return False
        return bool(self.pin.computeCollisions(self.model, self.data, self._meshes, self._mesh_data, q, True))

    def env_collides(self, q: np.ndarray) -> bool:
        """Whether the robot overlaps a surface or obstacle at ``q`` (beyond the end-effector clearance)."""
        if self._env is None:
            return False
        return bool(self.pin.computeCollisions(self.model, self.data, self._env, q, True))

    def check(self, q: np.ndarray, self_collision: bool = True, env_collision: bool = True) -> str | None:
        """``"self_collision"``, ``"env_collision"`` or None."""
        if env_collision and self.env_collides(q):
            return "env_collision"
        if self_collision and self.self_collides(q):
            return "self_collision"
        return None

    def pushes(self, q: np.ndarray, keep: Iterable[str] = (), margin: float = 0.02,
               self_collision: bool = False) -> dict[str, np.ndarray]:
        """Where to move the links in collision at ``q``: ``{URDF frame: world target}``.

        For each robot body in collision with a surface or obstacle (except the
        end-effector bodies of ``keep``), a frame is pushed along the separating
        normal by the penetration depth plus ``margin`` (m): the end-effector
        frame for the body of a free hand or foot, the root link (the whole
        body moves away) for any other body. With ``self_collision``, the two
        bodies of each colliding self pair are pushed apart instead (their link
        frames, half the way each). Pushes of one frame add up. A local repair,
        in the spirit of the dissertation's obstacle-avoiding local
        optimisation (Ch. IV §4.3).
        """
        pin = self.pin
        skip = {i for ee in keep for i in self.distal.get(ee, ())}
        moves: dict[int, np.ndarray] = {}

        def add(frame: int, move: np.ndarray) -> None:
            moves[frame] = moves.get(frame, np.zeros(3)) + move

        if self_collision:
            geometry, data = self.self_geometry, self.self_data
        else:
            geometry, data = self.env_geometry, self.env_data
        pin.computeCollisions(self.model, self.data, geometry, data, q, False)
        pin.updateFramePlacements(self.model, self.data)
        objects = geometry.geometryObjects
        for k, pair in enumerate(geometry.collisionPairs):
            if not data.collisionResults[k].isCollision():
                continue
            result = pin.computeDistance(geometry, data, k)
            normal = np.asarray(result.normal, dtype=float)         # from the first body to the second
            length = float(np.linalg.norm(normal))
            if length < 1e-9:
                continue
            step = normal / length * (max(0.0, -float(result.min_distance)) + margin)
            if self_collision:
                for body, sign in ((pair.first, -0.5), (pair.second, 0.5)):
                    if body not in skip:
                        add(self._distal_frame.get(body, int(objects[body].parentFrame)), sign * step)
            elif pair.first not in skip:
                # a free hand (or foot) moves its end-effector frame; any other body moves the whole body
                add(self._distal_frame.get(pair.first, self.root_frame), -step)
        return {str(self.model.frames[f].name): np.asarray(self.data.oMf[f].translation, dtype=float) + move
                for f, move in moves.items()}

    def frame_position(self, frame: str) -> np.ndarray:
        """World position of a URDF frame at the configuration of the last query."""
        return np.asarray(self.data.oMf[self.model.getFrameId(frame)].translation, dtype=float)

    def env_contacts(self, q: np.ndarray) -> list[tuple[str, str]]:
        """(robot geometry, surface/obstacle name) pairs in collision at ``q`` (diagnostics; slow)."""
        pin = self.pin
        pin.computeCollisions(self.model, self.data, self.env_geometry, self.env_data, q, False)
        names = self.env_geometry.geometryObjects
        return [(names[p.first].name, names[p.second].name) for k, p in enumerate(self.env_geometry.collisionPairs)
                if self.env_data.collisionResults[k].isCollision()]

    def self_contacts(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Robot collision-mesh pairs in collision at ``q`` (diagnostics; slow)."""
        pin = self.pin
        pin.computeCollisions(self.model, self.data, self._meshes, self._mesh_data, q, False)
        names = self._meshes.geometryObjects
        return [(names[p.first].name, names[p.second].name) for k, p in enumerate(self._meshes.collisionPairs)
                if self._mesh_data.collisionResults[k].isCollision()]


__all__ = ["CollisionScene", "robot_hulls"]
