"""Alg. 2's novelty rule and §4.4.2's clustering of a library under the Hausdorff distance (Eq. 4.3).

A cluster's diameter is its largest pairwise distance; every clustering here
keeps every diameter ≤ d_max = 0.5 and represents a cluster by its medoid,
the member with the least sum of squared distances to the other members.

Two methods, both on the pairwise distance matrix:

``kmeans``
    The dissertation's schedule: K-means for K = 1, 2, … until every
    cluster's diameter is ≤ d_max. Under a non-Euclidean distance the mean is
    the medoid, so each K runs k-medoids (Voronoi iteration from a few
    farthest-first starts; assignment to the nearest medoid, medoid update).
``complete``
    Complete-linkage agglomerative clustering cut at height d_max
    (:func:`scipy.cluster.hierarchy.linkage`): a merge's height is the
    diameter of the merged cluster, so the cut gives the guarantee directly.

Plans of different end-effector sets are ∞ apart (Eq. 4.2) and never share a
cluster; ∞ is replaced by a finite distance far above d_max for the methods.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import squareform

D_MIN = 0.1
"""Alg. 2: a plan closer than this to a stored plan is not added."""
D_MAX = 0.5
"""§4.4.2: the largest cluster diameter."""
METHODS = ("complete", "kmeans")
"""Clustering methods, the default first (docs/plugins/library.md has the measurement behind it)."""
KMEDOIDS_ITERATIONS = 50
"""Most Voronoi iterations of one k-medoids run (it stops earlier when the medoids settle)."""
KMEDOIDS_STARTS = 5
"""Farthest-first starts tried per K by the ``kmeans`` schedule (k-medoids finds local optima)."""


def is_novel(distances: np.ndarray, d_min: float = D_MIN) -> bool:
    """Alg. 2: a plan is novel when its distance to every stored plan is ≥ ``d_min``."""
    return bool(np.all(np.asarray(distances) >= d_min))


@dataclass(frozen=True)
class Clustering:
    """A partition of plans ``0..m-1``: label per plan, medoid and diameter per cluster."""

    labels: np.ndarray
    medoids: np.ndarray
    diameters: np.ndarray

    def members(self, cluster: int) -> np.ndarray:
        return np.flatnonzero(self.labels == cluster)


def _finite(distances: np.ndarray, d_max: float) -> np.ndarray:
    finite = distances[np.isfinite(distances)]
    ceiling = 10.0 * max(d_max, float(finite.max()) if finite.size else 0.0) + 1.0
    return np.where(np.isfinite(distances), distances, ceiling)


def medoid(distances: np.ndarray, members: np.ndarray) -> int:
    """The member with the least sum of squared distances to the others (ties: the smallest index)."""
    block = distances[np.ix_(members, members)]
    return int(members[int(np.argmin((block ** 2).sum(axis=1)))])


def _finish(distances: np.ndarray, labels: np.ndarray) -> Clustering:
    """Relabel ``0..k-1`` by first member and compute medoids and diameters (on the true distances)."""
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))
    labels = order[inverse.reshape(-1)]
    clusters = range(int(labels.max()) + 1) if labels.size else range(0)
    medoids, diameters = [], []
    for k in clusters:
        members = np.flatnonzero(labels == k)
        medoids.append(medoid(distances, members))
        diameters.append(float(distances[np.ix_(members, members)].max()))
    return Clustering(labels.astype(np.int64), np.array(medoids, dtype=np.int64), np.array(diameters))


def complete_linkage(distances: np.ndarray, d_max: float = D_MAX) -> Clustering:
    """Complete linkage cut at ``d_max``: every cluster's diameter ≤ ``d_max``."""
    distances = np.asarray(distances, dtype=float)
    if len(distances) < 2:
        return _finish(distances, np.zeros(len(distances), dtype=np.int64))
    tree = linkage(squareform(_finite(distances, d_max), checks=False), method="complete")
    return _finish(distances, fcluster(tree, t=d_max, criterion="distance"))


def _kmedoids(distances: np.ndarray, k: int, first: int) -> np.ndarray:
    """Labels of a k-medoids (Voronoi iteration) run from a farthest-first start at plan ``first``."""
    medoids = [first]
    while len(medoids) < k:
        medoids.append(int(np.argmax(distances[:, medoids].min(axis=1))))
    medoids_array = np.array(medoids)
    labels = np.argmin(distances[:, medoids_array], axis=1)
    for _ in range(KMEDOIDS_ITERATIONS):
        updated = np.array([medoid(distances, np.flatnonzero(labels == j)) if np.any(labels == j)
                            else medoids_array[j] for j in range(k)])
        labels = np.argmin(distances[:, updated], axis=1)
        if np.array_equal(updated, medoids_array):
            break
        medoids_array = updated
    return labels


def _largest_diameter(distances: np.ndarray, labels: np.ndarray) -> float:
    return max(float(distances[np.ix_(m, m)].max()) for m in (np.flatnonzero(labels == j) for j in np.unique(labels)))


def kmeans_schedule(distances: np.ndarray, d_max: float = D_MAX, starts: int = KMEDOIDS_STARTS) -> Clustering:
    """§4.4.2's schedule: k-medoids for K = 1, 2, … until every diameter ≤ ``d_max``.

    Each K runs from up to ``starts`` farthest-first starts (the first plans
    of a farthest-first traversal from the library's medoid: its extremes)
    and keeps the first run that meets ``d_max``; singletons (K = m) end it.
    """
    distances = np.asarray(distances, dtype=float)
    m = len(distances)
    if m == 0:
        return _finish(distances, np.zeros(0, dtype=np.int64))
    finite = _finite(distances, d_max)
    firsts = [int(np.argmin((finite ** 2).sum(axis=1)))]
    while len(firsts) < min(m, starts):
        firsts.append(int(np.argmax(finite[:, firsts].min(axis=1))))
    for k in range(1, m):
        for first in firsts:
            labels = _kmedoids(finite, k, first)
            if _largest_diameter(finite, labels) <= d_max:
                return _finish(distances, labels)
    return _finish(distances, np.arange(m))


def cluster(distances: np.ndarray, method: str = METHODS[0], d_max: float = D_MAX) -> Clustering:
    """Cluster a library from its pairwise Eq. 4.3 distances with ``method`` (see :data:`METHODS`)."""
    if method == "complete":
        return complete_linkage(distances, d_max)
    if method == "kmeans":
        return kmeans_schedule(distances, d_max)
    raise ValueError(f"unknown clustering method {method!r} (one of {list(METHODS)})")


__all__ = ["D_MAX", "D_MIN", "METHODS", "Clustering", "cluster", "complete_linkage", "is_novel",
           "kmeans_schedule", "medoid"]
