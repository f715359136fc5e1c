"""Contract check of a :class:`~clamber.interfaces.PlanLibrary`, with seeded stepping-stone problems.

* :func:`stepping_problem` — a seeded environment of tilted stepping stones
  (and a wall for a palm) with a walking plan whose every contact lies on a
  stone: a library's test data with a known fit.
* :func:`move_environment` / :func:`move_plan` — the same moved rigidly
  (x, y, z, yaw), for the retrieval part of the contract.
* :func:`check_plan_library` — Alg. 2's novelty rule, sizes and clusters,
  cluster diameters and medoids (§4.4.2), Alg. 3's candidate order, all
  against an independent brute-force Eq. 4.2/4.3 written here.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from clamber.interfaces import LibraryPlan, PlanLibrary
from clamber.model.geometry import frame_from_normal_and_heading, frame_from_normal_up, matrix_to_quaternion
from clamber.model.types import Action, ActionType, Contact, Environment, Stance

D_MIN, D_MAX, W_ROTATION = 0.1, 0.5, 0.5
"""The contract's constants: Alg. 2's d_min, §4.4.2's d_max, Eq. 4.2's w_r (m)."""
HALF_WIDTH = 0.18
"""Half the lateral distance (m) between the feet of :func:`stepping_problem`'s plans."""


def _stone(center: np.ndarray, rotation: np.ndarray, half: tuple[float, float]) -> list[list[float]]:
    a, b = half
    corners = [(a, -b), (a, b), (-a, b), (-a, -b)]  # counter-clockwise seen from the normal
    return [[float(v) for v in center + rotation @ np.array([x, y, 0.0])] for x, y in corners]


def stepping_problem(seed: int, steps: int = 6, palm: bool = False,
                     robot: str = "talos") -> tuple[dict[str, Any], LibraryPlan]:
    """A seeded SPEC §1 environment document and a walking plan on it (world frame).

    The feet (0.36 m apart) alternate, right first, over ``steps`` stones
    tilted ≤ 8°, 0.32 m square, none touching another: strides of 0.2–0.3 m
    (0.35–0.45 m off the start patch and onto the last stone), heights
    changing ≤ 5 cm a step, the heading drifting a little; the last stride and
    the closing step of the trailing foot land on one flat stone, the goal.
    With ``palm``, the left palm is placed on a wall patch after the second
    step and lifted two steps later. The provenance holds each transition's
    cost (its ``distance``: how far the contact moved).
    """
    rng = np.random.default_rng(seed)
    surfaces: list[dict[str, Any]] = [{"vertices": _stone(np.zeros(3), np.eye(3), (0.16, 0.36)), "kind": "ground"}]
    contacts = {"left_foot": Contact("left_foot", np.array([0.0, HALF_WIDTH, 0.0]), np.eye(3), 0),
                "right_foot": Contact("right_foot", np.array([0.0, -HALF_WIDTH, 0.0]), np.eye(3), 0)}
    stances, actions = [Stance(contacts)], []
    centre, heading, height = np.zeros(2), 0.0, 0.0
    for step in range(steps + 1):
        foot = "right_foot" if step % 2 == 0 else "left_foot"
        if step < steps:
            heading += float(rng.normal(0.0, 0.1))
            stride = rng.uniform(0.35, 0.45) if step in (0, steps - 1) else rng.uniform(0.2, 0.3)
            centre = centre + float(stride) * np.array([math.cos(heading), math.sin(heading)])
            height += float(rng.uniform(-0.05, 0.05))
        side = HALF_WIDTH if foot == "left_foot" else -HALF_WIDTH
        xy = centre + side * np.array([-math.sin(heading), math.cos(heading)])
        tilt, azimuth = math.radians(float(rng.uniform(0.0, 8.0))), float(rng.uniform(-math.pi, math.pi))
        if step >= steps - 1:  # the last pair of feet stands on one flat stone, the goal on it
            tilt = 0.0
        normal = np.array([math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)])
        rotation = frame_from_normal_and_heading(normal, heading)
        position = np.array([xy[0], xy[1], height])
        if step < steps - 1:
            surfaces.append({"vertices": _stone(position, rotation, (0.16, 0.16)), "kind": "ground"})
        elif step == steps - 1:
            surfaces.append({"vertices": _stone(np.array([centre[0], centre[1], height]), rotation, (0.16, 0.36)),
                             "kind": "ground"})
        stances.append(stances[-1].replace(Contact(foot, position, rotation, len(surfaces) - 1)))
        actions.append(Action(foot, ActionType.MOVE))
        if palm and step in (1, 3):
            if step == 1:
                wall = np.array([centre[0], centre[1], height + 1.0]) + 0.55 * np.array(
                    [-math.sin(heading), math.cos(heading), 0.0])
                wall_rotation = frame_from_normal_up(np.array([math.sin(heading), -math.cos(heading), 0.0]))
                surfaces.append({"vertices": _stone(wall, wall_rotation, (0.2, 0.2)), "kind": "wall"})
                stances.append(stances[-1].replace(Contact("left_hand", wall, wall_rotation, len(surfaces) - 1)))
                actions.append(Action("left_hand", ActionType.ADD))
            else:
                stances.append(stances[-1].without("left_hand"))
                actions.append(Action("left_hand", ActionType.BREAK))
    costs = []
    for before, after, action in zip(stances, stances[1:], actions):
        moved = 0.0 if action.type is ActionType.BREAK or action.end_effector not in before else float(
            np.linalg.norm(after[action.end_effector].position - before[action.end_effector].position))
        costs.append({"total": moved, "terms": {"distance": moved}})
    goal = stances[-1].feet_midpoint
    document = {"format": "clamber.environment/1", "name": f"stepping_{seed}", "friction": 0.5,
                "surfaces": surfaces,
                "start": {ee: {"position": [float(v) for v in c.position], "quaternion": [0.0, 0.0, 0.0, 1.0]}
                          for ee, c in contacts.items()},
                "goal": {"position": [float(v) for v in goal], "radius": 0.2}}
    plan = LibraryPlan(tuple(stances), tuple(actions), robot, {"environment": {"name": document["name"]},
                                                               "seed": seed, "costs": costs})
    return document, plan


def _motion(x: float, y: float, z: float, theta: float) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, z])


def move_environment(document: Mapping[str, Any], x: float, y: float, z: float, theta: float) -> dict[str, Any]:
    """A copy of an environment document moved rigidly: rotated by ``theta`` about z, then translated."""
    rotation, translation = _motion(x, y, z, theta)

    def point(p: Sequence[float]) -> list[float]:
        return [float(v) for v in rotation @ np.asarray(p, dtype=float) + translation]

    moved = dict(document)
    moved["surfaces"] = [{**s, "vertices": [point(v) for v in s["vertices"]]} for s in document["surfaces"]]
    yaw = [0.0, 0.0, math.sin(theta / 2.0), math.cos(theta / 2.0)]
    moved["start"] = {ee: {"position": point(c["position"]), "quaternion": _compose(yaw, c["quaternion"])}
                      for ee, c in document["start"].items()}
    moved["goal"] = {**document["goal"], "position": point(document["goal"]["position"])}
    return moved


def _compose(a: Sequence[float], b: Sequence[float]) -> list[float]:
    """The quaternion product ``a ⊗ b`` (``[x, y, z, w]``)."""
    (ax, ay, az, aw), (bx, by, bz, bw) = a, b
    return [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz]


def move_plan(plan: LibraryPlan, x: float, y: float, z: float, theta: float) -> LibraryPlan:
    """A copy of a plan moved rigidly like :func:`move_environment`."""
    rotation, translation = _motion(x, y, z, theta)
    stances = tuple(Stance({c.end_effector: Contact(c.end_effector, rotation @ c.position + translation,
                                                    rotation @ c.rotation, c.surface) for c in s})
                    for s in plan.stances)
    return LibraryPlan(stances, plan.actions, plan.robot, plan.provenance, plan.trajectory)


def jitter_plan(plan: LibraryPlan, amplitude: float) -> LibraryPlan:
    """A copy of a plan with every contact moved by at most ``amplitude`` (m) in xy, non-rigidly.

    The offset is a function of the contact's position, so a held contact
    stays one contact.
    """
    def moved(c: Contact) -> Contact:
        x, y, _ = c.position
        direction = np.array([math.sin(37.0 * x + 11.0 * y), math.cos(29.0 * y - 13.0 * x), 0.0])
        offset = amplitude * direction / math.sqrt(2)
        return Contact(c.end_effector, c.position + offset, c.rotation, c.surface)

    return LibraryPlan(tuple(Stance({c.end_effector: moved(c) for c in s}) for s in plan.stances), plan.actions,
                       plan.robot, plan.provenance, plan.trajectory)


def _aligned(plan: LibraryPlan) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Brute-force §4.4.1: the plan's distinct contacts (first appearance), start at 0, goal on +x."""
    seen: dict[tuple[Any, ...], Contact] = {}
    for stance in plan.stances:
        for contact in stance:
            seen.setdefault((contact.end_effector, contact.identity), contact)
    first, last = plan.stances[0], plan.stances[-1]
    start, goal = first.feet_midpoint, last.feet_midpoint
    theta = math.atan2(goal[1] - start[1], goal[0] - start[0])
    rotation, _ = _motion(0.0, 0.0, 0.0, -theta)
    positions = np.array([rotation @ (c.position - start) for c in seen.values()])
    quaternions = np.array([matrix_to_quaternion(rotation @ c.rotation) for c in seen.values()])
    return positions, quaternions, [c.end_effector for c in seen.values()]


def brute_force_distance(a: LibraryPlan, b: LibraryPlan) -> float:
    """Eq. 4.3 under Eq. 4.2 with plain loops (the check's independent reference)."""
    pa, qa, ea = _aligned(a)
    pb, qb, eb = _aligned(b)

    def eta(i: int, j: int) -> float:
        if ea[i] != eb[j]:
            return math.inf
        return float(np.linalg.norm(pa[i] - pb[j])) + W_ROTATION * (1.0 - min(1.0, abs(float(qa[i] @ qb[j]))))

    forward = max(min(eta(i, j) for j in range(len(pb))) for i in range(len(pa)))
    backward = max(min(eta(i, j) for i in range(len(pa))) for j in range(len(pb)))
    return max(forward, backward)


def check_plan_library(library_factory: Callable[[], PlanLibrary],
                       environment_loader: Callable[[dict[str, Any]], Environment] | None = None) -> None:
    """Raise ``AssertionError`` where a plan library breaks the :class:`PlanLibrary` contract.

    ``library_factory()`` gives a fresh, empty library for Talos with the
    defaults d_min = 0.1, d_max = 0.5. The check adds eight stepping plans
    (two with a palm) and near-copies of two of them (moved 1 cm: < d_min),
    then holds the library to Alg. 2, §4.4.2 and (with
    ``environment_loader``, which turns a SPEC §1 document into an
    :class:`Environment`) Alg. 3: a stored plan moved rigidly into a moved
    copy of its own environment is the first candidate, with Ξ ≈ 0, and a
    second rigid motion retrieves the same plans with the same Ξ (± 0.005).
    """
    library = library_factory()
    assert len(library) == 0, f"a fresh library holds {len(library)} plans"
    problems = [stepping_problem(seed, steps=4 + seed % 4, palm=seed in (2, 5)) for seed in range(8)]
    plans = [plan for _, plan in problems]
    near = [jitter_plan(plans[i], 0.01) for i in (1, 4)]
    stored: list[tuple[int, LibraryPlan]] = []
    for plan in plans + near:
        distances = [brute_force_distance(plan, other) for _, other in stored]
        novel = all(d >= D_MIN for d in distances)
        (plan_id,) = library.add([plan])
        assert (plan_id is not None) == novel, (
            f"add() returned {plan_id!r} for a plan at distance {min(distances, default=math.inf):.4f} "
            f"from the library (d_min = {D_MIN}): Alg. 2 {'adds' if novel else 'rejects'} it")
        if plan_id is not None:
            stored.append((plan_id, plan))
    assert len(library) == len(stored), f"len(library) = {len(library)} after {len(stored)} novel plans"
    by_id = dict(stored)
    clusters = library.clusters()
    members = [m for c in clusters for m in c.members]
    assert sorted(members) == sorted(by_id), f"clusters hold {sorted(members)}, the library {sorted(by_id)}"
    for c in clusters:
        pairs = [[brute_force_distance(by_id[i], by_id[j]) if i != j else 0.0 for j in c.members] for i in c.members]
        diameter = max(max(row) for row in pairs)
        assert diameter <= D_MAX + 1e-9, f"cluster {c.cluster} has diameter {diameter:.4f} > d_max = {D_MAX}"
        assert abs(c.diameter - diameter) <= 1e-6, f"cluster {c.cluster} reports diameter {c.diameter}, is {diameter}"
        sums = [sum(d * d for d in row) for row in pairs]
        best = min(sums)
        assert c.representative in c.members and sums[list(c.members).index(c.representative)] <= best + 1e-9, (
            f"cluster {c.cluster}: representative {c.representative} is not the medoid")
    if environment_loader is None:
        return
    target = 3
    motion = (1.7, -0.8, 0.25, 2.1)
    document, plan = problems[target]
    candidates = library.candidates(environment_loader(move_environment(document, *motion)))
    assert candidates, "no candidate for a moved copy of a stored plan's own environment"
    _check_order(candidates, clusters)
    first = candidates[0]
    assert by_id.get(first.plan_id) is plan, (
        f"the first candidate is plan {first.plan_id}, not the stored plan moved into its moved environment")
    assert first.score <= 0.02, f"the moved plan's Ξ is {first.score:.4f}, not ≈ 0"
    expected = move_plan(plan, *motion)
    error = max(float(np.linalg.norm(a[ee].position - b[ee].position))
                for a, b in zip(first.plan.stances, expected.stances) for ee in a.end_effectors)
    assert error <= 0.02, f"the retrieved plan's contacts lie {error:.4f} m from the moved plan's"
    elsewhere = {c.plan_id: c.score for c in library.candidates(environment_loader(move_environment(
        document, -2.4, 3.1, -0.4, -0.9)))}
    assert set(elsewhere) == {c.plan_id for c in candidates}, "another rigid motion retrieves other plans"
    drift = max(abs(elsewhere[c.plan_id] - c.score) for c in candidates)
    assert drift <= 0.005, f"Ξ changes by {drift:.4f} under a rigid motion of the environment"


def _check_order(candidates: Sequence[Any], clusters: Sequence[Any]) -> None:
    """Alg. 3: contiguous clusters, by their representative's Ξ where it is a candidate; members by Ξ."""
    order = [c.cluster for c in candidates]
    runs = [k for i, k in enumerate(order) if i == 0 or order[i - 1] != k]
    assert len(runs) == len(set(runs)), f"candidates interleave clusters: {order}"
    for k in runs:
        scores = [c.score for c in candidates if c.cluster == k]
        assert scores == sorted(scores), f"cluster {k}'s members are not in Ξ order: {scores}"
    representative = {c.cluster: c.representative for c in clusters}
    score = {c.plan_id: c.score for c in candidates}
    heads = [score[representative[k]] for k in runs if representative[k] in score]
    assert heads == sorted(heads), f"clusters are not in their representatives' Ξ order: {heads}"


__all__ = ["brute_force_distance", "check_plan_library", "jitter_plan", "move_environment", "move_plan",
           "stepping_problem"]
