"""A synthetic depth camera: the point cloud one viewpoint sees of an environment (issue 14 benchmarks, tests).

Samples are drawn uniformly on the environment's surfaces; the camera sees,
per angular ray bin (``bin_degrees`` in azimuth and elevation), only the
sample nearest to it — what lies behind is occluded — and measures its range
with Gaussian noise of ``noise`` (m) along the ray.
"""
from __future__ import annotations

import numpy as np

from clamber.model.types import Environment


def default_viewpoint(environment: Environment) -> np.ndarray:
    """1 m behind the scene's -x end, centred in y, 1.5 m above its highest point (a camera on a mast)."""
    corners = np.concatenate([s.vertices for s in environment.surfaces])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    return np.array([lo[0] - 1.0, (lo[1] + hi[1]) / 2, hi[2] + 1.5])


def depth_camera(environment: Environment, count: int, viewpoint: np.ndarray, noise: float, seed: int = 0,
                 bin_degrees: float = 0.03, oversample: int = 4) -> np.ndarray:
    """At most ``count`` points (n×3) of ``environment`` seen from ``viewpoint`` with range noise ``noise``.

    ``oversample × count`` surface samples compete for the ray bins; the nearest per bin is seen.
    """
    rng = np.random.default_rng(seed)
    a, b, c = [], [], []
    for surface in environment.surfaces:
        v = surface.vertices
        for k in range(1, len(v) - 1):
            a.append(v[0])
            b.append(v[k])
            c.append(v[k + 1])
    a, b, c = np.asarray(a), np.asarray(b), np.asarray(c)
    areas = np.linalg.norm(np.cross(b - a, c - a), axis=1) / 2
    pick = rng.choice(len(a), size=int(count * oversample), p=areas / areas.sum())
    r1, r2 = rng.random((2, len(pick)))
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    points = a[pick] + (b - a)[pick] * r1[:, None] + (c - a)[pick] * r2[:, None]
    ray = points - viewpoint
    distance = np.linalg.norm(ray, axis=1)
    azimuth, elevation = np.arctan2(ray[:, 1], ray[:, 0]), np.arcsin(ray[:, 2] / distance)
    bins = np.round(np.degrees(azimuth) / bin_degrees).astype(np.int64) * 1_000_000 + np.round(
        np.degrees(elevation) / bin_degrees).astype(np.int64)
    order = np.lexsort((distance, bins))
    first = np.concatenate([[True], bins[order][1:] != bins[order][:-1]])
    seen = order[first]
    depth = points[seen] - viewpoint
    depth *= (1 + rng.normal(0, noise, len(seen)) / np.linalg.norm(depth, axis=1))[:, None]
    cloud = viewpoint + depth
    return cloud[rng.permutation(len(cloud))[:count]]


__all__ = ["default_viewpoint", "depth_camera"]
