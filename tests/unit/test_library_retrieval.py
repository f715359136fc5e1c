"""Retrieval of §4.5.2: Eq. 4.4, the rigid 4-DOF alignment of Eqs. 4.5–4.8, Alg. 3's order, the adaptation."""
from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from clamber.formats.environment import environment_from_document
from clamber.formats.plan import stance_document
from clamber.interfaces.plan_library import PlanCluster
from clamber.model.robot import load_robot
from clamber.validate import validate_plan
from clamber_library.adaptation import adapt, align_normals, plan_actions
from clamber_library.regions import compute_regions
from clamber_library.retrieval import alg3_order, align_plans, pose_region_distance, retrieve
from clamber_library.sequence import ContactSequence, aligned_sequence, transform_sequence

ROBOT = load_robot("talos")


def _pfs_plan(scene: str) -> dict[str, Any]:
    """A real PFS plan of a builtin scene (first solution), as ``clamber plan env=<scene>`` writes it."""
    from omegaconf import OmegaConf

    from clamber.app.cli import compose
    from clamber.app.compose import build_planner, load_env
    from clamber.formats.plan import plan_document
    from clamber.interfaces import SearchLimits

    cfg, registry = compose([f"env={scene}", "time_limit=20", "search.stop_at_first=true", "plot=null",
                             "progress=false"])
    environment = load_env(scene, 0)
    outcome = build_planner(cfg, registry, environment, ROBOT).plan(SearchLimits(time_limit=20.0))
    assert outcome.status == "success"
    document = plan_document(outcome, environment, ROBOT, OmegaConf.to_container(cfg, resolve=True))
    assert validate_plan(document, environment, ROBOT).ok
    return document


@pytest.fixture(scope="module")
def flat() -> tuple[dict[str, Any], list[Any]]:
    from clamber.formats.plan import stance_from_document

    document = _pfs_plan("flat")
    return document, [stance_from_document(s) for s in document["stances"]]


def moved_document(document: dict[str, Any], x: float, y: float, z: float, theta: float) -> dict[str, Any]:
    """An environment document moved rigidly: rotated by ``theta`` about z, then translated."""
    rotation, shift = Rotation.from_euler("z", theta), np.array([x, y, z])
    moved = copy.deepcopy(document)
    for surface in moved["surfaces"]:
        surface["vertices"] = (rotation.apply(np.array(surface["vertices"])) + shift).tolist()
    for contact in moved["start"].values():
        contact["position"] = (rotation.apply(np.array(contact["position"])) + shift).tolist()
        contact["quaternion"] = (rotation * Rotation.from_quat(contact["quaternion"])).as_quat().tolist()
    moved["goal"]["position"] = (rotation.apply(np.array(moved["goal"]["position"])) + shift).tolist()
    for box in moved.get("obstacles", []):
        box["center"] = (rotation.apply(np.array(box["center"])) + shift).tolist()
        box["quaternion"] = (rotation * Rotation.from_quat(box["quaternion"])).as_quat().tolist()
    return moved


def _with_positions(sequence: ContactSequence, positions: np.ndarray) -> ContactSequence:
    return ContactSequence(positions, sequence.rotations, sequence.effectors, sequence.stance_contacts,
                           sequence.start_feet, sequence.goal_feet, sequence.length, sequence.surfaces)


def test_pose_region_distance_is_eq_4_4() -> None:
    centres = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.5]])
    radii = np.array([0.1, 0.2])
    normals = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])   # a floor disk and a wall disk facing -x
    tilt = math.radians(60.0)
    positions = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.2], [0.9, 0.1, 0.5]])
    pose_normals = np.array([[0.0, 0.0, 1.0], [math.sin(tilt), 0.0, math.cos(tilt)], [-1.0, 0.0, 0.0]])
    xi, translation, d_ori = pose_region_distance(positions, pose_normals, centres, radii, normals)
    assert xi[0, 0] == 0.0                                             # at the centre of the floor disk
    assert translation[1, 0] == pytest.approx(math.hypot(0.5 - 0.1, 0.2))
    assert d_ori[1, 0] == pytest.approx(0.5)
    assert xi[1, 0] == pytest.approx(math.hypot(0.4, 0.2) + 0.5 * 0.5)
    # 0.1 m in front of the wall, inside the disk's radius in the wall plane: only d_z
    assert xi[2, 1] == pytest.approx(0.1)
    # the floor pose against the wall disk: d_xy = |(y', z')| - r = 0.5 - 0.2, d_z = 1.0, d_ori = 1
    assert xi[0, 1] == pytest.approx(math.hypot(0.3, 1.0) + 0.5)


@pytest.mark.parametrize("motion", [(1.3, -0.7, 0.25, 2.1), (-3.0, 2.0, -0.4, -0.8), (0.0, 0.0, 0.0, math.pi)])
def test_a_plan_moved_rigidly_with_its_environment_is_found_with_that_transform(flat, motion) -> None:
    document, stances = flat
    sequence, world = aligned_sequence(stances)
    env_doc = moved_document(document["environment"]["document"], *motion)
    environment = environment_from_document(env_doc)
    # a decoy: the same plan with every contact after the fourth raised 5 cm (off the floor)
    bent = _with_positions(sequence, sequence.positions + np.where(np.arange(len(sequence))[:, None] > 3,
                                                                    [0.0, 0.0, 0.05], 0.0))
    found = retrieve(environment, ROBOT, [bent, sequence], [PlanCluster(0, 0, (0,), 0.0), PlanCluster(1, 1, (1,), 0.0)])
    assert [entry[:2] for entry in found] == [(1, 1), (0, 0)] and found[1][2] > 0.01
    index, _, score, transform = found[0]
    assert score < 0.01
    # T_rp applied to the aligned plan = the environment's motion ∘ the plan's own alignment
    rotation = Rotation.from_euler("z", motion[3])
    expected_xyz = rotation.apply(world[:3, 3]) + motion[:3]
    expected_theta = math.atan2(world[1, 0], world[0, 0]) + motion[3]
    assert transform[:3] == pytest.approx(expected_xyz, abs=1e-6)
    assert math.remainder(transform[3] - expected_theta, 2 * math.pi) == pytest.approx(0.0, abs=1e-6)
    # and it adapts without changes: the adapted plan is the moved plan, valid in the moved environment
    adapted = adapt(transform_sequence(sequence, *transform), compute_regions(environment, ROBOT), environment)
    assert adapted is not None
    new_stances, actions = adapted
    assert len(new_stances) == len(stances)
    for before, after in zip(stances, new_stances):
        assert after.end_effectors == before.end_effectors
        for contact in before:
            moved = rotation.apply(contact.position) + motion[:3]
            assert after[contact.end_effector].position == pytest.approx(moved, abs=1e-6)
            assert after[contact.end_effector].surface == contact.surface
    assert [(a.end_effector, a.type.value) for a in actions] == \
        [(t["end_effector"], t["type"]) for t in document["transitions"]]
    plan = {**document, "environment": {"name": environment.name, "sha256": environment.sha256,
                                        "document": env_doc},
            "stances": [stance_document(s) for s in new_stances]}
    report = validate_plan(plan, environment, ROBOT)
    assert report.ok, report.summary()


def test_a_plan_where_its_environment_has_no_surfaces_is_rejected(flat) -> None:
    document, stances = flat
    sequence, _ = aligned_sequence(stances)
    env_doc = copy.deepcopy(document["environment"]["document"])
    # only two small patches: one under the start feet, one at the goal; nothing where the steps land
    goal = np.array(env_doc["goal"]["position"])
    env_doc["surfaces"] = [
        {"vertices": [[-0.25, -0.25, 0.0], [0.25, -0.25, 0.0], [0.25, 0.25, 0.0], [-0.25, 0.25, 0.0]],
         "kind": "ground"},
        {"vertices": (goal + [[-0.25, -0.25, 0.0], [0.25, -0.25, 0.0], [0.25, 0.25, 0.0], [-0.25, 0.25, 0.0]])
         .tolist(), "kind": "ground"}]
    environment = environment_from_document(env_doc)
    alignment = align_plans([sequence], compute_regions(environment, ROBOT))
    assert not alignment.accepted[0] and alignment.scores[0] == math.inf
    assert retrieve(environment, ROBOT, [sequence], [PlanCluster(0, 0, (0,), 0.0)]) == []


def test_plans_aligned_together_match_plans_aligned_one_by_one(flat) -> None:
    document, stances = flat
    sequence, _ = aligned_sequence(stances)
    rng = np.random.default_rng(4)
    plans = []
    for _ in range(5):
        plans.append(_with_positions(sequence, sequence.positions +
                                     rng.normal(0.0, 0.03, sequence.positions.shape) * [1.0, 1.0, 0.0]))
    regions = compute_regions(environment_from_document(moved_document(document["environment"]["document"],
                                                                        0.4, 0.3, 0.1, 0.7)), ROBOT)
    together = align_plans(plans, regions)
    for k, plan in enumerate(plans):
        alone = align_plans([plan], regions)
        assert together.transforms[k] == pytest.approx(alone.transforms[0], abs=1e-9)
        assert together.scores[k] == pytest.approx(alone.scores[0], abs=1e-9)


def test_alg3_order_clusters_by_representative_then_members() -> None:
    scores = np.array([0.30, 0.05, 0.20, 0.10, np.inf, 0.01, 0.40, np.inf])
    clusters = [PlanCluster(7, 0, (0, 1, 2), 0.4),       # representative Ξ 0.30
                PlanCluster(3, 3, (3, 4, 5), 0.4),       # representative Ξ 0.10; plan 4 rejected
                PlanCluster(5, 7, (6, 7), 0.4)]          # representative rejected: last
    expected = [(5, 3), (3, 3), (1, 7), (2, 7), (0, 7), (6, 5)]
    assert alg3_order(scores, clusters, "representative") == expected
    assert alg3_order(scores, clusters) == expected  # here the best members rank the clusters the same way


def test_cluster_order_best_puts_the_best_fitting_plan_first() -> None:
    """A non-medoid plan that fits exactly leads with ``best``; Alg. 3 as written ranks its cluster by the medoid."""
    scores = np.array([0.30, 0.001, 0.10, 0.12])
    clusters = [PlanCluster(0, 0, (0, 1), 0.4), PlanCluster(1, 2, (2, 3), 0.4)]
    assert alg3_order(scores, clusters) == [(1, 0), (0, 0), (2, 1), (3, 1)]
    assert alg3_order(scores, clusters, "representative") == [(2, 1), (3, 1), (1, 0), (0, 0)]


def test_plan_actions_and_normal_alignment(flat) -> None:
    _, stances = flat
    assert [a.end_effector for a in plan_actions(stances)] == \
        [next(ee for ee in after.end_effectors if ee not in before or before[ee].identity != after[ee].identity)
         for before, after in zip(stances, stances[1:])]
    frames = Rotation.from_euler("zyx", [[0.7, 0.0, 0.0], [0.3, 0.2, -0.1]]).as_matrix()
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    aligned = align_normals(frames, normals)
    assert aligned[0] == pytest.approx(frames[0])                      # already level: unchanged
    assert aligned[1][:, 2] == pytest.approx(normals[1])
    heading = aligned[1][:, 0]
    assert math.atan2(heading[1], heading[0]) == pytest.approx(0.3, abs=0.03)   # the yaw is kept
    assert np.allclose(aligned[1].T @ aligned[1], np.eye(3))


def test_nearest_regions_is_the_least_eq_4_4_distance_in_range() -> None:
    from clamber.scenes import load_scene
    from clamber_library.retrieval import ATTRACTIVE_ORIENTATION, ATTRACTIVE_RANGE, nearest_regions

    regions = compute_regions(load_scene("rubble_field", 0), ROBOT)
    rng = np.random.default_rng(11)
    picked = rng.integers(0, len(regions), 1000)
    points = regions.centres[picked] + rng.normal(0.0, 0.15, (1000, 3)) * [1.0, 1.0, 0.1]
    normals = regions.normals[rng.permutation(picked)]
    effectors = rng.integers(0, 4, 1000)
    nearest, xi = nearest_regions(points, normals, effectors, regions)
    dense, translation, d_ori = pose_region_distance(points, normals, regions.centres, regions.radii, regions.normals)
    dense[~((translation < ATTRACTIVE_RANGE) & (d_ori < ATTRACTIVE_ORIENTATION) & regions.effectors[:, effectors].T)] \
        = np.inf
    best = dense.min(axis=1)
    assert 200 < np.isfinite(best).sum() < 1000          # both outcomes occur
    assert np.array_equal(np.isfinite(xi), np.isfinite(best)) and np.array_equal(nearest >= 0, np.isfinite(best))
    hit = nearest >= 0
    assert xi[hit] == pytest.approx(best[hit], abs=1e-12)
    assert dense[np.flatnonzero(hit), nearest[hit]] == pytest.approx(best[hit], abs=1e-12)


def test_a_plan_retrieved_into_a_rolled_copy_of_its_environment_adapts_onto_the_floor(flat) -> None:
    document, stances = flat
    sequence, _ = aligned_sequence(stances)
    roll = Rotation.from_euler("x", 3.0, degrees=True)
    env_doc = copy.deepcopy(document["environment"]["document"])
    for surface in env_doc["surfaces"]:
        surface["vertices"] = roll.apply(np.array(surface["vertices"])).tolist()
    for contact in env_doc["start"].values():
        contact["position"] = roll.apply(np.array(contact["position"])).tolist()
        contact["quaternion"] = (roll * Rotation.from_quat(contact["quaternion"])).as_quat().tolist()
    env_doc["goal"]["position"] = roll.apply(np.array(env_doc["goal"]["position"])).tolist()
    environment = environment_from_document(env_doc)
    found = retrieve(environment, ROBOT, [sequence], [PlanCluster(0, 0, (0,), 0.0)])
    assert len(found) == 1 and 0.0 < found[0][2] < 0.05        # the plan is level, the floor is not
    adapted = adapt(transform_sequence(sequence, *found[0][3]), compute_regions(environment, ROBOT), environment)
    assert adapted is not None
    new_stances, _ = adapted
    floor = environment.surfaces[0]
    normal = floor.normal
    assert new_stances[0].key() == environment.start.key() and environment.reached_goal(new_stances[-1])
    for stance in new_stances:
        for contact in stance:
            assert float(floor.signed_distance(contact.position)) == pytest.approx(0.0, abs=1e-9)
            assert contact.normal == pytest.approx(normal, abs=1e-9)
    plan = {**document, "environment": {"name": environment.name, "sha256": environment.sha256,
                                        "document": env_doc},
            "stances": [stance_document(s) for s in new_stances]}
    report = validate_plan(plan, environment, ROBOT)
    assert report.ok, report.summary()


def test_a_step_projected_onto_the_contact_it_left_is_not_adapted(flat) -> None:
    document, stances = flat
    sequence, world = aligned_sequence(stances)
    environment = environment_from_document(document["environment"]["document"])
    regions = compute_regions(environment, ROBOT)
    placed = transform_sequence(sequence, *_pose(world))
    assert adapt(placed, regions, environment) is not None
    # the third contact (the first step) moved back onto the contact of the same foot it replaces
    stepped = sequence.stance_contacts[1]
    moved = next(k for k in stepped if k not in sequence.stance_contacts[0])
    left = next(k for k in sequence.stance_contacts[0] if sequence.effectors[k] == sequence.effectors[moved])
    positions = placed.positions.copy()
    positions[moved] = positions[left]
    assert adapt(_with_positions(placed, positions), regions, environment) is None


def _pose(world: np.ndarray) -> tuple[float, float, float, float]:
    return float(world[0, 3]), float(world[1, 3]), float(world[2, 3]), math.atan2(world[1, 0], world[0, 0])


@pytest.mark.parametrize("plan_id", [1, 111, 230])
def test_a_shipped_plan_moved_with_its_environment_is_retrieved_first(plan_id) -> None:
    """Issue 11: a stored plan's own environment moved rigidly (x, y, z, yaw) retrieves that plan first,
    with the smallest Ξ of the whole shipped library (≤ 0.03 m: contacts near stone edges lie just
    outside the region disks, which keep the footprint's half diagonal from every edge).

    The first, a middle and the last plan of the shipped library (230 plans). Of every tenth plan,
    21 of 23 are retrieved first; plan 121 comes second behind plan 20, which fits its environment
    0.0006 m better (Ξ 0.0271 against 0.0277), and plan 171's own Ξ is 0.041."""
    import clamber_library
    from clamber.formats.environment import environment_from_document
    from clamber.interfaces import PlanningContext
    from clamber.model.robot import load_robot
    from clamber.testing.library import move_environment
    from clamber_library.library import SqlitePlanLibrary
    from clamber_library.store import PlanStore

    path = Path(clamber_library.__file__).parent / "libraries" / "talos" / "library.sqlite"
    store = PlanStore(path, read_only=True)
    plan, _ = store.plan(plan_id)
    document = store.environment_document(plan.provenance["environment"]["sha256"])
    environment = environment_from_document(move_environment(document, 1.3, -0.7, 0.2, 0.9), "moved")
    library = SqlitePlanLibrary(SqlitePlanLibrary.Config(path=str(path)), PlanningContext(environment, load_robot()))
    candidates = library.candidates(environment)
    assert candidates[0].plan_id == plan_id
    assert candidates[0].score <= 0.03
    assert all(c.score >= candidates[0].score for c in candidates)
