"""The batched collision queries (NumPy separating-axis filter + fcl boolean narrow phase) against plain fcl."""
from __future__ import annotations

import fcl
import numpy as np
from scipy.spatial.transform import Rotation

from clamber.app.compose import load_env
from clamber.model.collision import CollisionWorld, boxes_overlap


def _manager_hits(world: CollisionWorld, size, rotation, center) -> set[int]:
    """Owners a box touches by fcl's own broad phase with contact generation (the query the filter replaces)."""
    manager = fcl.DynamicAABBTreeCollisionManager()
    manager.registerObjects(world.objects)
    manager.setup()
    query = fcl.CollisionObject(fcl.Box(*size), fcl.Transform(rotation, center))
    data = fcl.CollisionData(fcl.CollisionRequest(num_max_contacts=len(world.objects), enable_contact=True),
                             fcl.CollisionResult())
    manager.collide(query, data, fcl.defaultCollisionCallback)
    owner = {id(g): o for g, o in zip(world._geometries, world.owners.tolist())}
    return {owner[id(g)] for c in data.result.contacts for g in (c.o1, c.o2) if id(g) in owner}


def test_boxes_collide_matches_fcl_on_rubble() -> None:
    env = load_env("rubble_field", 0)
    world = CollisionWorld(env)
    rng = np.random.default_rng(3)
    n = 300
    surfaces = rng.integers(0, len(env.surfaces), n)
    centers = np.array([env.surfaces[s].vertices[rng.integers(0, len(env.surfaces[s].vertices))] for s in surfaces])
    centers += rng.normal(0.0, 0.15, (n, 3))
    rotations = Rotation.random(n, random_state=4).as_matrix()
    sizes = rng.uniform(0.05, 0.3, (n, 3))
    got = world.boxes_collide(sizes, rotations, centers, surfaces)
    expected = np.array([bool(_manager_hits(world, sizes[i], rotations[i], centers[i]) - {int(surfaces[i])})
                         for i in range(n)])
    assert 40 < expected.sum() < n - 40                     # both verdicts occur
    np.testing.assert_array_equal(got, expected)
    assert world.narrow_phase_calls < 3 * n                  # the filter leaves fcl a fraction of the pairs
    assert world.box_collides(sizes[0], rotations[0], centers[0], ignore=(int(surfaces[0]),)) == expected[0]


def test_boxes_overlap_matches_fcl() -> None:
    rng = np.random.default_rng(5)
    n = 400
    a = (rng.uniform(0.05, 0.3, (n, 3)), Rotation.random(n, random_state=6).as_matrix(), rng.normal(0, 0.2, (n, 3)))
    b = (rng.uniform(0.05, 0.3, (n, 3)), Rotation.random(n, random_state=7).as_matrix(), rng.normal(0, 0.2, (n, 3)))
    got = boxes_overlap(*a, *b)
    expected = np.array([fcl.collide(fcl.CollisionObject(fcl.Box(*a[0][i]), fcl.Transform(a[1][i], a[2][i])),
                                     fcl.CollisionObject(fcl.Box(*b[0][i]), fcl.Transform(b[1][i], b[2][i])),
                                     fcl.CollisionRequest(), fcl.CollisionResult()) > 0 for i in range(n)])
    assert 40 < expected.sum() < n - 40
    np.testing.assert_array_equal(got, expected)
