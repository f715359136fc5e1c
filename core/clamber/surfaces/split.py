"""Splitting a grown cloud region into the planes it merged (sequential RANSAC on the region's points).

Region growing (:mod:`clamber.surfaces.planes`) joins neighbours pairwise, so
it chains across a gentle crease: two rubble stones tilted 5° apart with a
2 cm step between them become one region whose least-squares plane fits
neither (the rubble cloud's worst normal was 4.7°, its worst offset 5 cm).
Each region is therefore refitted, and while more than 2 % of its points lie
farther than ``flatness`` from its plane it is split:

1. hypotheses are planes through sampled points with their own (local PCA)
   normals; the one with the most inliers — points within ``flatness`` of
   it whose normals agree within ``angle`` — wins (RANSAC, Fischler & Bolles
   1981, with point-normal hypotheses instead of point triples);
2. the winner is refitted to its inliers and the inliers recounted;
3. the inliers' connected pieces (in the region's neighbour graph) are kept
   as planes; the rest of the region goes back to step 1, piece by piece.

Points that end in no piece of ``min_points`` (the mixed voxels along a
crease) belong to no region.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from clamber.surfaces.planes import components, fit_plane, groups

HYPOTHESES = 48          # plane hypotheses per RANSAC round
OUTLIER_SHARE = 0.02     # a region is flat when at most this share of its points is off its plane
REASSIGN_ROUNDS = 4      # boundary refinement rounds (a k-NN neighbourhood each)


def pieces(members: np.ndarray, pairs: np.ndarray, count: int) -> list[np.ndarray]:
    """Connected pieces of node subset ``members`` in the graph ``pairs`` (global node indices)."""
    local = np.full(count, -1, dtype=np.int64)
    local[members] = np.arange(len(members))
    inside = pairs[(local[pairs[:, 0]] >= 0) & (local[pairs[:, 1]] >= 0)]
    labels = components(len(members), local[inside])
    return [members[g] for g in groups(labels)]


def flat(points: np.ndarray, normals: np.ndarray, members: np.ndarray, flatness: float) -> bool:
    normal, offset, _ = fit_plane(points[members], normals[members].mean(axis=0))
    off = np.abs(points[members] @ normal - offset) > flatness
    return float(off.mean()) <= OUTLIER_SHARE


def split_region(points: np.ndarray, normals: np.ndarray, members: np.ndarray,
                 region_pairs: Callable[[], np.ndarray], flatness: float, angle: float, min_points: int,
                 rng: np.random.Generator) -> list[np.ndarray]:
    """The planes of one grown region (module docstring); ``region_pairs()`` gives the region's agreeing
    neighbour pairs (asked for only when the region is not flat)."""
    cos_angle = math.cos(angle)
    done: list[np.ndarray] = []
    work = [members]
    pairs = None
    while work:
        part = work.pop()
        if len(part) < min_points:
            continue
        if flat(points, normals, part, flatness):
            done.append(part)
            continue
        sample = part[rng.choice(len(part), size=min(HYPOTHESES, len(part)), replace=False)]
        hyp_normals = normals[sample]
        hyp_offsets = np.einsum("ij,ij->i", hyp_normals, points[sample])
        inliers = (np.abs(points[part] @ hyp_normals.T - hyp_offsets) <= flatness) \
            & (normals[part] @ hyp_normals.T >= cos_angle)
        best = int(np.argmax(inliers.sum(axis=0)))
        chosen = part[inliers[:, best]]
        normal, offset, _ = fit_plane(points[chosen], hyp_normals[best])
        keep = (np.abs(points[part] @ normal - offset) <= flatness) & (normals[part] @ normal >= cos_angle)
        if not keep.any():
            continue
        pairs = region_pairs() if pairs is None else pairs
        for piece in pieces(part[keep], pairs, len(points)):
            if len(piece) >= min_points:
                done.append(piece)
        work.extend(pieces(part[~keep], pairs, len(points)))
    return done


def settle(points: np.ndarray, normals: np.ndarray, parts: list[np.ndarray],
           crossing: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], angle: float,
           rounds: int = REASSIGN_ROUNDS) -> list[np.ndarray]:
    """Points along a boundary moved to the neighbouring plane they lie nearer to (k-planes refinement).

    A threshold (``flatness``) lets the first plane found claim a strip of its
    neighbour along their crease, as wide as the planes take to diverge by
    that much (9 cm for two walls 3° apart at 5 mm). Each round, a point with a
    neighbour (``crossing(owner)``: the pairs ``(i, j)`` of the k-NN graph, or
    a height map's 4-neighbours, whose points two different parts own) in another part joins that part when
    it lies nearer to its plane and agrees with its normal within ``angle``;
    the planes are refitted between rounds, so the boundary walks to the
    crease a neighbourhood per round.
    """
    cos_angle = math.cos(angle)
    owner = np.full(len(points), -1, dtype=np.int64)
    for k, members in enumerate(parts):
        owner[members] = k
    for _ in range(rounds):
        fits = [fit_plane(points[m], normals[m].mean(axis=0)) if len(m) >= 3 else (np.zeros(3), 0.0, None)
                for m in members_of(owner, len(parts))]
        plane_normals = np.array([f[0] for f in fits])
        plane_offsets = np.array([f[1] for f in fits])
        i, j = crossing(owner)
        other = owner[j]
        residual_own = np.abs(np.einsum("ij,ij->i", points[i], plane_normals[owner[i]]) - plane_offsets[owner[i]])
        residual_other = np.abs(np.einsum("ij,ij->i", points[i], plane_normals[other]) - plane_offsets[other])
        better = (residual_other < residual_own) \
            & (np.einsum("ij,ij->i", normals[i], plane_normals[other]) >= cos_angle)
        if not better.any():
            break
        i, other, residual_other = i[better], other[better], residual_other[better]
        order = np.lexsort((residual_other, i))          # per point, its nearest other plane first
        first = np.concatenate([[True], i[order][1:] != i[order][:-1]])
        owner[i[order][first]] = other[order][first]
    return members_of(owner, len(parts))


def crossing_pairs(pairs: np.ndarray, owner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pairs ``(i, j)`` of ``pairs`` whose points are owned by two different parts (``owner`` ≥ 0)."""
    i, j = pairs[:, 0], pairs[:, 1]
    across = (owner[i] >= 0) & (owner[j] >= 0) & (owner[i] != owner[j])
    return i[across], j[across]


def members_of(owner: np.ndarray, count: int) -> list[np.ndarray]:
    """The points of each part ``0 … count-1`` of the ``owner`` labels (``-1``: none)."""
    order = np.argsort(owner, kind="stable")
    bounds = np.searchsorted(owner[order], np.arange(count + 1))
    return [order[bounds[k]:bounds[k + 1]] for k in range(count)]


__all__ = ["crossing_pairs", "settle", "split_region"]
