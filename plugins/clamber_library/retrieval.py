"""Retrieval (§4.5.2, Alg. 3): stored plans moved rigidly onto a query environment's contact regions, in order.

A stored plan is a rigid body with 4 DOF ``T_rp = (x, y, z, θ)`` (rotate its
aligned contact sequence by θ about z, then translate). Eq. 4.5 places it on
the start→goal line of the query; the pseudo-inverse Jacobian iteration of
Eqs. 4.6–4.7 then pulls every contact to its nearest contact region (Eq. 4.4,
within 0.3 m and orientation distance 0.3: the released code's attraction
range), the plan's first feet onto the start stance's feet and its goal point
(mean of the last feet) into the goal region. The plan's score is Ξ of
Eq. 4.8, the mean ξ of its contacts; a plan with a contact that no region
attracts is rejected. The released code's constants: at most 100 iterations,
the step norm clipped to 0.5, stop once a step is below 0.01.

Two choices of this implementation, both kept to what Eqs. 4.5–4.7 state:

* The attraction of a contact is the vector to the closest point of its
  region's disk (zero inside it but for the height above the surface); a
  contact inside its disk gives only the row along the region normal, so the
  freedom a disk leaves in its plane is not read as "stay where you are".
  The step is the full Gauss–Newton step ``J⁺ ċ`` of Eq. 4.7.
* The query's start is a stance, not just a point: the plan's first feet are
  pulled onto the start stance's feet (a start tolerance of 0 m per foot; the
  released code's start region of 0.1 m around the mean-feet point is
  ``start_tolerance=0.1``), because the adaptation places the start stance
  there exactly and a plan whose first feet are off would have its first steps
  lengthened by as much. Eq. 4.5 takes the direction of the start→goal line
  signed (the text writes ``|x_g − x_s|``, which would mirror plans heading
  towards −x) and ``z_0 = (z_s + z_g − h_rp) / 2`` with ``h_rp`` the plan's
  own goal height (the text's formula for a level plan, ``h_rp = 0``).

All plans are aligned together: their contacts are stacked, every iteration
finds the nearest region of every contact of the plans still moving at once
(:func:`nearest_regions`: k-d trees of the region centres, exact) and solves
one 4 × 4 normal-equation system per plan.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import chain
from typing import Sequence

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from clamber.interfaces.plan_library import PlanCluster
from clamber.model.robot import RobotModel
from clamber.model.types import Environment

from clamber_library.regions import ContactRegions, contact_regions
from clamber_library.sequence import ContactSequence

W_R = 0.5
"""w_r of Eq. 4.4 (m): the weight of the orientation distance (§4.6)."""
ATTRACTIVE_RANGE = 0.3
"""Largest translation distance (m) at which a region attracts a contact (the released code)."""
ATTRACTIVE_ORIENTATION = 0.3
"""Largest orientation distance 1 − n′·ẑ at which a region attracts a contact (the released code)."""
MAX_ITERATIONS = 100
MAX_STEP = 0.5
TOLERANCE = 0.01


@dataclass(frozen=True)
class Alignment:
    """The result of aligning P plans to one environment (Eqs. 4.5–4.8).

    Attributes
    ----------
    transforms
        ``T_rp = (x, y, z, θ)`` per plan (P×4).
    scores
        Ξ of Eq. 4.8 per plan (P,); ``inf`` for a rejected plan.
    accepted
        Whether every contact of the plan has a region in range (P,).
    matched
        The matched region of every stacked contact (N,, plans in order), −1 where none.
    iterations
        Iterations each plan took (P,).
    """

    transforms: np.ndarray
    scores: np.ndarray
    accepted: np.ndarray
    matched: np.ndarray
    iterations: np.ndarray


def pose_region_distance(positions: np.ndarray, normals: np.ndarray, centres: np.ndarray, radii: np.ndarray,
                         region_normals: np.ndarray, w_r: float = W_R) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 4.4 for every pose × region pair: ξ, the translation part and d_ori (each n×k).

    ``positions`` and ``normals`` (n×3) are the contact positions and
    contact-frame z axes; the region frame has z on the region normal, so
    ``z′ = (p − c)·n_cr``, ``|(x′, y′)| = |p − c − z′ n_cr|`` and
    ``n′·ẑ = n·n_cr``.
    """
    offset = positions[:, None, :] - centres[None, :, :]
    z = np.einsum("nkd,kd->nk", offset, region_normals)
    planar = np.sqrt(np.maximum(np.einsum("nkd,nkd->nk", offset, offset) - z * z, 0.0))
    d_xy = np.maximum(0.0, planar - radii[None, :])
    translation = np.hypot(d_xy, z)
    d_ori = 1.0 - normals @ region_normals.T
    return translation + w_r * d_ori, translation, d_ori


class _Stack:
    """The contacts of P aligned sequences stacked into arrays (plan frame)."""

    def __init__(self, sequences: Sequence[ContactSequence]) -> None:
        counts = np.array([len(s) for s in sequences], dtype=np.int64)
        self.count = len(sequences)
        self.plan = np.repeat(np.arange(self.count), counts)
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self.points = np.concatenate([s.positions for s in sequences]) if sequences else np.zeros((0, 3))
        self.normals = np.concatenate([s.rotations[:, :, 2] for s in sequences]) if sequences else np.zeros((0, 3))
        self.effectors = np.concatenate([s.effectors for s in sequences]) if sequences else np.zeros(0, np.int64)
        self.start_feet = np.array([[o + s.start_feet[0], o + s.start_feet[1]] for o, s in zip(offsets, sequences)],
                                   dtype=np.int64).reshape(-1, 2)
        self.goal_points = np.array([s.goal_point for s in sequences]).reshape(-1, 3)
        self.lengths = np.array([s.length for s in sequences], dtype=float)


def _rotate(theta: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rows of ``vectors`` rotated about z by the matching ``theta``."""
    c, s = np.cos(theta), np.sin(theta)
    return np.column_stack([c * vectors[:, 0] - s * vectors[:, 1], s * vectors[:, 0] + c * vectors[:, 1],
                            vectors[:, 2]])


def initial_transforms(stack: _Stack, regions: ContactRegions) -> np.ndarray:
    """Eq. 4.5: each plan's start on the query's start→goal line, facing the goal (P×4)."""
    start, goal = regions.start_centre, regions.goal_centre
    delta = goal[:2] - start[:2]
    l_sg = float(np.hypot(*delta))
    if l_sg > 1e-9:
        theta = math.atan2(delta[1], delta[0])
    else:
        feet = regions.start_feet
        theta = math.atan2(feet[0, 0] - feet[1, 0], -(feet[0, 1] - feet[1, 1]))   # left of the right foot
    total = regions.start_radius + regions.goal_radius
    share = regions.start_radius / total if total > 0.0 else 0.5
    shift = (l_sg - stack.lengths) * share
    transforms = np.empty((stack.count, 4))
    transforms[:, 0] = start[0] + shift * math.cos(theta)
    transforms[:, 1] = start[1] + shift * math.sin(theta)
    transforms[:, 2] = 0.5 * (start[2] + goal[2] - stack.goal_points[:, 2])
    transforms[:, 3] = theta
    return transforms


def _disk_residuals(points: np.ndarray, centres: np.ndarray, radii: np.ndarray,
                    normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vector from each point to the closest point of its disk, and whether the point lies over the disk."""
    offset = points - centres
    z = np.einsum("nd,nd->n", offset, normals)
    planar = offset - z[:, None] * normals
    rho = np.linalg.norm(planar, axis=1)
    inside = rho <= radii
    scale = np.where(inside, 1.0, radii / np.where(rho > 0.0, rho, 1.0))
    return centres + planar * scale[:, None] - points, inside


BANDS = (0.03, 0.1)
"""Region radii (m) that split each group's k-d trees (:func:`nearest_regions`)."""
NEAREST_CENTRES = 4


def nearest_regions(points: np.ndarray, normals: np.ndarray, effectors: np.ndarray, regions: ContactRegions,
                    w_r: float = W_R) -> tuple[np.ndarray, np.ndarray]:
    """The nearest region in range (Eq. 4.4) of each contact and its ξ: (N,) indices (−1: none) and ξ (inf).

    A region is in range of a contact its end effector may use when the
    translation part of ξ is below :data:`ATTRACTIVE_RANGE` and d_ori below
    :data:`ATTRACTIVE_ORIENTATION`. Exact, in two k-d tree passes per group of
    end effectors (feet, palms): the regions of the nearest centres give each
    contact an upper bound U on its least ξ; since ξ ≥ |p − c| − r, only
    regions with ``|p − c| < r + min(U, 0.3)`` can do better, which one ball
    query per band of radii finds (radius ``min(U, 0.3)`` + the band's largest r).
    """
    nearest = np.full(len(points), -1, dtype=np.int64)
    xi = np.full(len(points), np.inf)
    prepared = _prepare(regions)
    for rows, tree, bands in prepared.groups:
        candidates = np.flatnonzero(regions.effectors[rows[0], effectors])
        if not len(candidates):
            continue
        here = points[candidates]
        k = min(NEAREST_CENTRES, len(rows))
        _, first = tree.query(here, k=k)
        contact = np.repeat(np.arange(len(candidates)), k)
        region = rows[np.asarray(first).reshape(-1)]
        bound = np.full(len(candidates), np.inf)
        _best_of(here, normals[candidates], contact, region, regions, prepared.normals, w_r, bound, None)
        reach = np.minimum(bound, ATTRACTIVE_RANGE)
        contacts, found = [contact], [region]
        for band_rows, band_tree, band_radius in bands:
            lists = band_tree.query_ball_point(here, reach + band_radius, return_sorted=False)
            sizes = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))
            contacts.append(np.repeat(np.arange(len(candidates)), sizes))
            found.append(band_rows[np.fromiter(chain.from_iterable(lists), dtype=np.int64, count=sizes.sum())])
        local_xi = np.full(len(candidates), np.inf)
        local_nearest = np.full(len(candidates), -1, dtype=np.int64)
        _best_of(here, normals[candidates], np.concatenate(contacts), np.concatenate(found), regions,
                 prepared.normals, w_r, local_xi, local_nearest)
        better = local_xi < xi[candidates]
        xi[candidates[better]] = local_xi[better]
        nearest[candidates[better]] = local_nearest[better]
    return nearest, xi


def _best_of(points: np.ndarray, normals: np.ndarray, contact: np.ndarray, region: np.ndarray,
             regions: ContactRegions, region_normals: np.ndarray, w_r: float, xi: np.ndarray,
             nearest: np.ndarray | None) -> None:
    """Lower ``xi[i]`` (and set ``nearest[i]``) to the least in-range ξ over the pairs ``(contact, region)``."""
    axis = region_normals[region]
    offset = points[contact] - regions.centres[region]
    z = np.einsum("nd,nd->n", offset, axis)
    planar = np.sqrt(np.maximum(np.einsum("nd,nd->n", offset, offset) - z * z, 0.0))
    translation = np.hypot(np.maximum(0.0, planar - regions.radii[region]), z)
    d_ori = 1.0 - np.einsum("nd,nd->n", normals[contact], axis)
    keep = (translation < ATTRACTIVE_RANGE) & (d_ori < ATTRACTIVE_ORIENTATION)
    contact, region, distance = contact[keep], region[keep], (translation + w_r * d_ori)[keep]
    np.minimum.at(xi, contact, distance)
    if nearest is not None:
        best = distance == xi[contact]
        # the lowest region index among equally near ones: written in decreasing order, the last write wins
        order = np.argsort(-region[best], kind="stable")
        nearest[contact[best][order]] = region[best][order]


@dataclass(frozen=True)
class _Prepared:
    """Per regions object: for each group of regions sharing an end-effector mask, its rows, k-d tree of
    centres and ``(rows, tree, largest radius)`` per band of radii; and the region normals."""

    regions: ContactRegions
    groups: list[tuple[np.ndarray, cKDTree, list[tuple[np.ndarray, cKDTree, float]]]]
    normals: np.ndarray


_PREPARED: dict[int, _Prepared] = {}


def _prepare(regions: ContactRegions) -> _Prepared:
    """The k-d trees of :func:`nearest_regions` for ``regions``, built once (the last 8 regions objects)."""
    entry = _PREPARED.get(id(regions))
    if entry is not None and entry.regions is regions:
        return entry
    groups = []
    if len(regions):
        masks, inverse = np.unique(regions.effectors, axis=0, return_inverse=True)
        inverse = np.asarray(inverse).reshape(-1)
        edges = (0.0, *BANDS, math.inf)
        for k in range(len(masks)):
            rows = np.flatnonzero(inverse == k)
            bands = []
            for low, high in zip(edges, edges[1:]):
                band = rows[(regions.radii[rows] >= low) & (regions.radii[rows] < high)]
                if len(band):
                    bands.append((band, cKDTree(regions.centres[band]), float(regions.radii[band].max())))
            groups.append((rows, cKDTree(regions.centres[rows]), bands))
    entry = _Prepared(regions, groups, np.ascontiguousarray(regions.rotations[:, :, 2]))
    if len(_PREPARED) >= 8:
        _PREPARED.clear()
    _PREPARED[id(regions)] = entry
    return entry


def align_plans(sequences: Sequence[ContactSequence], regions: ContactRegions, w_r: float = W_R,
                start_tolerance: float = 0.0, max_iterations: int = MAX_ITERATIONS, max_step: float = MAX_STEP,
                tolerance: float = TOLERANCE) -> Alignment:
    """Align every plan rigidly to the regions (Eqs. 4.5–4.7) and score it (Eq. 4.8), all plans at once."""
    stack = _Stack(sequences)
    transforms = initial_transforms(stack, regions)
    active = np.ones(stack.count, dtype=bool)
    iterations = np.zeros(stack.count, dtype=np.int64)
    up = np.array([0.0, 0.0, 1.0])
    for _ in range(max_iterations):
        plans = np.flatnonzero(active)
        if not len(plans):
            break
        rows = np.flatnonzero(active[stack.plan])
        owner = stack.plan[rows]
        theta = transforms[owner, 3]
        local = _rotate(theta, stack.points[rows])
        points = local + transforms[owner, :3]
        nearest, _ = nearest_regions(points, _rotate(theta, stack.normals[rows]), stack.effectors[rows], regions,
                                     w_r)
        hit = nearest >= 0
        region = nearest[hit]
        residual, inside = _disk_residuals(points[hit], regions.centres[region], regions.radii[region],
                                           regions.rotations[region, :, 2])
        axis = regions.rotations[region, :, 2]
        # the start feet onto the start stance's feet, the goal point into the goal region
        feet = stack.start_feet[plans].reshape(-1)
        foot_local = _rotate(transforms[stack.plan[feet], 3], stack.points[feet])
        foot_points = foot_local + transforms[stack.plan[feet], :3]
        foot_targets = np.tile(regions.start_feet, (len(plans), 1))
        foot_residual, foot_inside = _disk_residuals(foot_points, foot_targets, np.full(len(feet), start_tolerance),
                                                     np.tile(up, (len(feet), 1)))
        goal_local = _rotate(transforms[plans, 3], stack.goal_points[plans])
        goal_residual, goal_inside = _disk_residuals(goal_local + transforms[plans, :3],
                                                     np.tile(regions.goal_centre, (len(plans), 1)),
                                                     np.full(len(plans), regions.goal_radius),
                                                     np.tile(up, (len(plans), 1)))
        lever = np.concatenate([local[hit], foot_local, goal_local])
        error = np.concatenate([residual, foot_residual, goal_residual])
        over = np.concatenate([inside, foot_inside, goal_inside])
        normal = np.concatenate([axis, np.tile(up, (len(feet) + len(plans), 1))])
        owners = np.concatenate([owner[hit], stack.plan[feet], plans])
        step = _gauss_newton_steps(lever, error, over, normal, owners, stack.count)[plans]
        norms = np.linalg.norm(step, axis=1)
        step *= np.minimum(1.0, max_step / np.maximum(norms, 1e-300))[:, None]
        transforms[plans] += step
        iterations[plans] += 1
        active[plans[norms < tolerance]] = False
    theta = transforms[stack.plan, 3]
    points = _rotate(theta, stack.points) + transforms[stack.plan, :3]
    nearest, xi = nearest_regions(points, _rotate(theta, stack.normals), stack.effectors, regions, w_r)
    accepted = np.ones(stack.count, dtype=bool)
    accepted[np.unique(stack.plan[nearest < 0])] = False
    sums = np.bincount(stack.plan, weights=np.where(nearest >= 0, xi, 0.0), minlength=stack.count)
    counts = np.bincount(stack.plan, minlength=stack.count)
    scores = np.where(accepted & (counts > 0), sums / np.maximum(counts, 1), np.inf)
    transforms[:, 3] = np.remainder(transforms[:, 3] + math.pi, 2.0 * math.pi) - math.pi
    return Alignment(transforms, scores, accepted & (counts > 0), nearest, iterations)


def _gauss_newton_steps(lever: np.ndarray, error: np.ndarray, over: np.ndarray, normal: np.ndarray,
                        owners: np.ndarray, count: int) -> np.ndarray:
    """Eq. 4.7 per plan, ``Ṫ = J⁺ ċ``, from the per-row Jacobians of Eq. 4.6 (count×4).

    Row i is a point ``R(θ) q_i + t`` with ``lever = R(θ) q_i``: its Jacobian
    is ``[[1, 0, 0, −(R q)_y], [0, 1, 0, (R q)_x], [0, 0, 1, 0]]`` (the
    released code's ``−r sin(φ+θ)``, ``r cos(φ+θ)``). A point over its disk
    keeps only the component along the disk normal (projector ``n nᵀ``).
    The normal equations ``JᵀPJ Ṫ = JᵀP ċ`` are summed per plan and solved by
    the pseudo-inverse, which is ``J⁺`` of Eq. 4.7.
    """
    jacobian = np.zeros((len(lever), 3, 4))
    jacobian[:, 0, 0] = jacobian[:, 1, 1] = jacobian[:, 2, 2] = 1.0
    jacobian[:, 0, 3], jacobian[:, 1, 3] = -lever[:, 1], lever[:, 0]
    projector = np.where(over[:, None, None], normal[:, :, None] * normal[:, None, :], np.eye(3)[None])
    weighted = np.einsum("nkl,nlj->nkj", projector, jacobian)                 # P J
    hessian = np.einsum("nki,nkj->nij", jacobian, weighted).reshape(len(lever), 16)
    gradient = np.einsum("nki,nk->ni", weighted, error)                        # (PJ)ᵀ e = Jᵀ P e
    indicator = sparse.csr_matrix((np.ones(len(owners)), (owners, np.arange(len(owners)))),
                                  shape=(count, len(owners)))
    h = np.asarray(indicator @ hessian).reshape(count, 4, 4)
    g = np.asarray(indicator @ gradient)
    return np.einsum("pij,pj->pi", np.linalg.pinv(h), g)


#: how :func:`alg3_order` ranks clusters: by the representative's Ξ (Alg. 3 as written), or by the best member's
CLUSTER_ORDERS = ("best", "representative")


def alg3_order(scores: np.ndarray, clusters: Sequence[PlanCluster],
               cluster_order: str = "best") -> list[tuple[int, int]]:
    """Alg. 3's order: clusters one after the other, members by their own Ξ; rejected plans left out.

    ``scores[i]`` is plan ``i``'s Ξ (``inf`` when rejected). Clusters are
    ranked by their representative's Ξ (``cluster_order="representative"``,
    the text's Alg. 3, where only the representatives are aligned first) or
    by their best member's Ξ (``"best"``, the default: every plan is aligned
    in the same batch anyway, so the best-fitting plan of the whole library
    comes first — a plan moved rigidly into a moved copy of its own
    environment leads even when it is not its cluster's medoid). A cluster
    whose representative was rejected comes after the others (by its best
    member). Returns ``(plan index, cluster id)`` pairs; ties go to the lower index.
    """
    if cluster_order not in CLUSTER_ORDERS:
        raise ValueError(f"cluster_order must be one of {CLUSTER_ORDERS}, got {cluster_order!r}")

    def cluster_key(cluster: PlanCluster) -> tuple[float, float, int]:
        best = min((float(scores[m]) for m in cluster.members), default=math.inf)
        if cluster_order == "best":
            return best, float(scores[cluster.representative]), cluster.cluster
        return float(scores[cluster.representative]), best, cluster.cluster

    order = []
    for cluster in sorted(clusters, key=cluster_key):
        members = sorted((m for m in cluster.members if math.isfinite(scores[m])), key=lambda m: (scores[m], m))
        order.extend((int(m), int(cluster.cluster)) for m in members)
    return order


def retrieve(environment: Environment, robot: RobotModel, sequences: Sequence[ContactSequence],
             clusters: Sequence[PlanCluster], cluster_order: str = "best",
             ) -> list[tuple[int, int, float, tuple[float, float, float, float]]]:
    """The stored plans that fit ``environment`` in Alg. 3 order: ``(index, cluster, Ξ, (x, y, z, θ))``.

    ``sequences`` are the stored plans' aligned contact sequences; cluster
    members and representatives are indices into ``sequences``. Regions are
    cached per environment (:func:`contact_regions`).
    """
    if not sequences:
        return []
    alignment = align_plans(sequences, contact_regions(environment, robot))
    return [(index, cluster, float(alignment.scores[index]),
             tuple(float(v) for v in alignment.transforms[index]))  # type: ignore[misc]
            for index, cluster in alg3_order(alignment.scores, clusters, cluster_order)]


__all__ = ["ATTRACTIVE_ORIENTATION", "ATTRACTIVE_RANGE", "CLUSTER_ORDERS", "Alignment", "W_R", "align_plans", "alg3_order",
           "initial_transforms", "nearest_regions", "pose_region_distance", "retrieve"]
