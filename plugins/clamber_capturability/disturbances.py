"""External disturbances of §7.4: momentum-change samples with Voronoi-cell probabilities (Eq. 7.2).

A disturbance is an instant change δ ∈ ℝ³ of the linear centroidal momentum
(kg·m/s). The environment's ``disturbances`` block gives axis-aligned regions
of CoM positions, each with representative samples δ_i and the probability
``p`` that one disturbance happens within a window of ``WINDOW`` = 0.1 s.
At most one disturbance happens per window (Eq. 7.2), so the window
probabilities of the samples sum to ``p``:

    P(δ_i, T) = p_T · w_i,   Σ_i w_i = 1,

where ``w_i`` is the probability mass of δ_i's Voronoi cell under the
distribution the samples represent. The block's optional ``distribution``
(a uniform box of δ) gives the cells exactly (:func:`voronoi_weights`);
without it the samples share ``p`` evenly (SPEC §1, and §7.8: "we let
P(δ_i, 0.1) evenly divide P(D_high, 0.1)"). Over a window of ``T`` seconds
the probability of one disturbance is ``1 − (1 − p)^(T / 0.1)``.

Where regions overlap at a CoM position the first region holding it applies
(at most one disturbance distribution per place).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from clamber.model.types import Disturbance, Environment

WINDOW = 0.1   # s: the window of the environment's ``probability`` (SPEC §1, §7.8)


@dataclass(frozen=True)
class DisturbanceSet:
    """D(x) of Eq. 7.2 at one place: samples δ_i (k, 3) and P(δ_i, 0.1 s) (k,)."""

    samples: np.ndarray
    probabilities: np.ndarray
    region: int

    def over(self, duration: float) -> np.ndarray:
        """P(δ_i, T) for a window of ``duration`` seconds (one disturbance at most, Eq. 7.2)."""
        total = float(self.probabilities.sum())
        if total <= 0.0:
            return np.zeros_like(self.probabilities)
        window = 1.0 - (1.0 - total) ** (duration / WINDOW)
        return self.probabilities * (window / total)


def voronoi_weights(samples: np.ndarray, center: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Mass of each sample's Voronoi cell under a uniform distribution on a box (Eq. 7.2).

    Parameters
    ----------
    samples
        ``(k, 3)`` representative disturbances δ_i.
    center, size
        The box of δ (sides may be 0: the distribution lives on a face, edge or
        segment of lower dimension).

    Returns
    -------
    ``(k,)`` cell masses, summing to 1. The cell of δ_i is
    ``{x : |x − δ_i| ≤ |x − δ_j| ∀ j}``; samples that coincide share their cell
    evenly. The cell ∩ box is a convex polytope; its volume is exact
    (interval lengths in 1-D, the convex hull of the halfspace intersection
    otherwise).
    """
    samples = np.asarray(samples, dtype=float).reshape(-1, 3)
    center, size = np.asarray(center, dtype=float), np.asarray(size, dtype=float)
    free = np.flatnonzero(size > 0)
    if free.size == 0:
        raise ValueError("the distribution box must have a positive side")
    unique, inverse = np.unique(samples, axis=0, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    lo, hi = (center - size / 2)[free], (center + size / 2)[free]
    fixed = np.setdiff1d(np.arange(3), free)
    volumes = np.array([_cell_volume(unique, i, free, fixed, center, lo, hi) for i in range(len(unique))])
    volumes /= volumes.sum()
    counts = np.bincount(inverse, minlength=len(unique))
    return volumes[inverse] / counts[inverse]


def _cell_volume(points: np.ndarray, i: int, free: np.ndarray, fixed: np.ndarray, center: np.ndarray,
                 lo: np.ndarray, hi: np.ndarray) -> float:
    """Volume (in the box's free dimensions) of the Voronoi cell of ``points[i]`` inside the box."""
    d = len(free)
    # bisector of i and j: 2 (p_j − p_i)·x ≤ |p_j|² − |p_i|², with x fixed at ``center`` in ``fixed``
    others = np.delete(points, i, axis=0)
    a = 2.0 * (others - points[i])
    b = np.sum(others ** 2, axis=1) - np.sum(points[i] ** 2)
    b = b - a[:, fixed] @ center[fixed]
    a = a[:, free]
    box_a = np.vstack([np.eye(d), -np.eye(d)])
    box_b = np.concatenate([hi, -lo])
    A, B = np.vstack([a, box_a]), np.concatenate([b, box_b])
    if d == 1:
        upper = min((B[k] / A[k, 0] for k in range(len(B)) if A[k, 0] > 0), default=math.inf)
        lower = max((B[k] / A[k, 0] for k in range(len(B)) if A[k, 0] < 0), default=-math.inf)
        return max(0.0, upper - lower)
    # Chebyshev centre: an interior point (and whether the cell meets the box at all)
    norms = np.linalg.norm(A, axis=1)
    result = linprog(np.r_[np.zeros(d), -1.0], A_ub=np.c_[A, norms], b_ub=B,
                     bounds=[(None, None)] * d + [(0.0, None)], method="highs")
    if result.status != 0 or result.x[-1] <= 1e-9 * float(np.max(hi - lo)):
        return 0.0
    halfspaces = np.c_[A, -B]
    vertices = HalfspaceIntersection(halfspaces, result.x[:d]).intersections
    return float(ConvexHull(vertices).volume)


def sample_probabilities(disturbance: Disturbance) -> np.ndarray:
    """P(δ_i, 0.1 s) of one region's samples: ``probability`` times their Voronoi weights."""
    if disturbance.distribution is None:
        weights = np.full(len(disturbance.samples), 1.0 / len(disturbance.samples))
    else:
        weights = voronoi_weights(disturbance.samples, *disturbance.distribution)
    return disturbance.probability * weights


class DisturbanceField:
    """D(x) for every CoM position of an environment (§7.4), vectorised over positions."""

    def __init__(self, environment: Environment) -> None:
        regions = environment.disturbances
        self.sets = [DisturbanceSet(np.asarray(d.samples, dtype=float), sample_probabilities(d), k)
                     for k, d in enumerate(regions)]
        self._lo = np.array([d.center - d.size / 2 for d in regions]).reshape(-1, 3)
        self._hi = np.array([d.center + d.size / 2 for d in regions]).reshape(-1, 3)

    @property
    def empty(self) -> bool:
        """No disturbance anywhere."""
        return not self.sets

    def region_of(self, positions: np.ndarray) -> np.ndarray:
        """Index of the region holding each of ``(n, 3)`` positions (the first one), −1 for none."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        if not self.sets:
            return np.full(len(positions), -1)
        inside = np.all((positions[:, None, :] >= self._lo[None]) & (positions[:, None, :] <= self._hi[None]),
                        axis=2)
        return np.where(inside.any(axis=1), np.argmax(inside, axis=1), -1)

    def at(self, position: Sequence[float]) -> DisturbanceSet | None:
        """D(x) at one CoM position, ``None`` where no region holds it."""
        k = int(self.region_of(np.asarray(position, dtype=float))[0])
        return None if k < 0 else self.sets[k]
