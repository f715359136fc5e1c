"""Collision avoidance of the elastic strip (Ch. IV §4.3, priority 2): self-collision constraints and the
pairs near a waypoint.

* :class:`SelfAvoidance`: every pair of self-collision hulls within reach of
  each other becomes a linear constraint of the step at its closest points, a
  half-space of the joint space (the repulsive control points of elastic
  strips, Brock and Khatib 2002, as a hard constraint);
* :class:`NearPairs`: the few collision pairs a waypoint's steps need to test,
  found once by testing every pair.

Used by :mod:`clamber_kinematics.ces`; every frame's checks still test every
pair (:class:`~clamber_kinematics.collision.CollisionScene`).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np


class NearPairs:
    """The collision pairs a waypoint's steps test: those within ``reach`` (m, beyond each pair's security
    margin) of the waypoint, found once by testing every pair and again when it has moved more than
    ``moved`` (rad or m, any coordinate of the configuration) since; a step then tests those
    few pairs only, not the hundreds of the model. Only the avoidance uses them: every frame's checks test
    every pair."""

    def __init__(self, model: Any, geometry: Any, margins: Sequence[float], reach: float = 0.1,
                 moved: float = 0.05) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model, self.data, self.geometry = model, model.createData(), geometry
        self.gdata = pin.GeometryData(geometry)
        for request, margin in zip(self.gdata.collisionRequests, margins):
            request.security_margin = float(margin) + reach
        self.moved = moved
        self._found: dict[int, tuple[Any, np.ndarray, list[int]]] = {}

    def clear(self) -> None:
        """Forget every waypoint (a new sequence: its tasks are new objects)."""
        self._found.clear()

    def pairs(self, key: Any, q: np.ndarray) -> list[int]:
        """The pair indices near waypoint ``key`` (its task) at ``q``."""
        found = self._found.get(id(key))
        # the coordinates' change (a quaternion's: about half the rotation's) bounds the configuration's
        if found is not None and found[0] is key and float(np.max(np.abs(found[1] - q))) <= self.moved:
            return found[2]
        self.pin.computeCollisions(self.model, self.data, self.geometry, self.gdata, q, False)
        near = [k for k, result in enumerate(self.gdata.collisionResults) if result.isCollision()]
        self._found[id(key)] = (key, np.array(q, dtype=float), near)
        return near


class SelfAvoidance:
    """Self-collision avoidance as linear constraints on the joints (level 2 of the strip, hard).

    For every pair of self-collision hulls (:class:`CollisionScene`) closer than
    ``activation`` at ``q``, with distance ``d``, witness points ``p₁``, ``p₂``
    and unit normal ``n`` from the first body to the second, the step must keep

        d + nᵀ (J₂(p₂) − J₁(p₁)) Δq ≥ min(d, margin),

    ``J(p)`` the world Jacobian of the point on its body: a pair never gets
    closer than ``margin`` (nor closer than it is, inside the margin), and two
    hulls that overlap (``d < 0``) move ``recovery`` apart per step,
    ``d + recovery`` in place of ``min(d, margin)``. The
    distance of two bodies of the robot depends on its joints only (the
    floating base moves both alike), so the constraint is a half-space of the
    joint space (placo ``JointSpaceHalfSpacesConstraint``, ``A q ≤ b``); ``Δq = 0``
    satisfies it but for the overlapping hulls (a step whose QP is then
    infeasible is tried again without their recovery). The linearisation acts where the bodies are closest,
    as the repulsive control points of elastic strips do (Brock and Khatib
    2002), not at the links' origins.
    """

    def __init__(self, scene: Any, margin: float, activation: float, recovery: float) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model = scene.model
        self.data = scene.model.createData()
        self.geometry = scene.self_geometry
        self.gdata = pin.GeometryData(self.geometry)
        for request in self.gdata.collisionRequests:
            request.security_margin = activation
        self.margin = margin
        self.recovery = recovery
        self.pairs = [(p.first, p.second) for p in self.geometry.collisionPairs]
        self.joints = [int(obj.parentJoint) for obj in self.geometry.geometryObjects]
        model = self.model
        # configuration column of each velocity column (revolute joints: one each; the base: none)
        self.columns = np.full(model.nv, -1, dtype=int)
        for joint in model.joints[2:]:
            if joint.nq == joint.nv:
                self.columns[joint.idx_v:joint.idx_v + joint.nv] = np.arange(joint.idx_q, joint.idx_q + joint.nq)

    def halfspaces(self, q: np.ndarray, recover: bool = True,
                   pairs: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``A`` (k × nq) and ``b`` (k) of the constraints ``A q' ≤ b`` of the step from ``q`` (one trivial
        row, ``0 ≤ 1``, when no pair is within the activation distance); without ``recover``, overlapping
        hulls need only not overlap more. ``pairs``: test only these (:class:`NearPairs`), else every pair."""
        pin, model, data = self.pin, self.model, self.data
        pin.computeJointJacobians(model, data, q)
        if pairs is None:
            pin.computeCollisions(model, data, self.geometry, self.gdata, q, False)
            hits = [k for k, result in enumerate(self.gdata.collisionResults) if result.isCollision()]
        else:
            pin.updateGeometryPlacements(model, data, self.geometry, self.gdata)
            hits = [k for k in pairs if pin.computeCollision(self.geometry, self.gdata, k)]
        rows, bounds = [], []
        jacobians: dict[int, np.ndarray] = {}
        for k in hits:
            distance = pin.computeDistance(self.geometry, self.gdata, k)
            d = float(distance.min_distance)
            normal = np.asarray(distance.normal, dtype=float)
            length = float(np.linalg.norm(normal))
            if length < 1e-9:
                continue
            normal /= length
            first, second = self.pairs[k]
            gradient = (normal @ self._point_jacobian(second, np.asarray(distance.getNearestPoint2()), jacobians)
                        - normal @ self._point_jacobian(first, np.asarray(distance.getNearestPoint1()), jacobians))
            row = np.zeros(model.nq)
            joints = self.columns >= 0
            row[self.columns[joints]] = -gradient[joints]
            rows.append(row)
            target = min(d, self.margin) if d >= 0.0 or not recover else min(self.margin, d + self.recovery)
            bounds.append(float(row @ q) + d - target)
        if not rows:
            return np.zeros((1, model.nq)), np.ones(1)
        return np.array(rows), np.array(bounds)

    def _point_jacobian(self, body: int, point: np.ndarray, jacobians: dict[int, np.ndarray]) -> np.ndarray:
        """World Jacobian (3 × nv) of a point fixed on a hull's joint (after :meth:`halfspaces`' kinematics;
        ``jacobians`` keeps each joint's of this configuration)."""
        pin, joint = self.pin, self.joints[body]
        jacobian = jacobians.get(joint)
        if jacobian is None:
            jacobian = jacobians[joint] = pin.getJointJacobian(self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED)
        x, y, z = (point - self.data.oMi[joint].translation).tolist()
        skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        return jacobian[:3] - skew @ jacobian[3:]


__all__ = ["NearPairs", "SelfAvoidance"]
