"""Alg. 2's novelty rule and §4.4.2's clustering (clamber_library.cluster): diameters, medoids, both methods."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.testing.library import jitter_plan, stepping_problem
from clamber_library.cluster import METHODS, cluster, complete_linkage, is_novel, kmeans_schedule
from clamber_library.distance import pairwise_hausdorff
from clamber_library.sequence import aligned_sequence


def library_distances(bases: int = 6, copies: int = 5, amplitude: float = 0.15) -> np.ndarray:
    """Pairwise Eq. 4.3 distances of ``bases`` stepping plans (two with a palm) and jittered copies of each."""
    plans = []
    for seed in range(bases):
        _, plan = stepping_problem(seed, steps=4 + seed % 3, palm=seed in (1, 4))
        plans += [plan] + [jitter_plan(plan, amplitude * (k + 1) / copies) for k in range(copies)]
    return pairwise_hausdorff([aligned_sequence(p.stances)[0] for p in plans])


def brute_force_medoid(distances: np.ndarray, members: list[int]) -> float:
    """The least sum of squared distances to the other members (the value a medoid attains)."""
    return min(sum(distances[i, j] ** 2 for j in members) for i in members)


@pytest.fixture(scope="module")
def distances() -> np.ndarray:
    return library_distances()


def test_novelty_is_every_distance_at_least_d_min():
    assert is_novel(np.array([]))
    assert is_novel(np.array([0.1, 3.0, math.inf]))
    assert not is_novel(np.array([0.5, 0.0999]))
    assert is_novel(np.array([0.05]), d_min=0.05) and not is_novel(np.array([0.05]), d_min=0.06)


@pytest.mark.parametrize("method", METHODS)
def test_every_cluster_has_diameter_at_most_d_max_and_a_medoid(distances, method):
    result = cluster(distances, method, d_max=0.5)
    m = len(distances)
    assert sorted(np.concatenate([result.members(k) for k in range(len(result.medoids))]).tolist()) == list(range(m))
    for k, representative in enumerate(result.medoids):
        members = result.members(k).tolist()
        diameter = max(distances[i, j] for i in members for j in members)
        assert diameter <= 0.5
        assert result.diameters[k] == diameter
        assert representative in members
        assert sum(distances[representative, j] ** 2 for j in members) == pytest.approx(
            brute_force_medoid(distances, members), abs=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_plans_of_different_end_effectors_never_share_a_cluster(distances, method):
    result = cluster(distances, method, d_max=0.5)
    for k in range(len(result.medoids)):
        members = result.members(k)
        assert np.all(np.isfinite(distances[np.ix_(members, members)]))


def test_well_separated_groups_are_found_by_both_methods():
    rng = np.random.default_rng(3)
    centres = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    points = np.concatenate([c + rng.uniform(-0.1, 0.1, (8, 2)) for c in centres])
    distances = np.linalg.norm(points[:, None] - points[None], axis=-1)
    truth = np.repeat(np.arange(3), 8)
    for result in (complete_linkage(distances, 0.5), kmeans_schedule(distances, 0.5)):
        assert len(result.medoids) == 3
        assert np.array_equal(result.labels, truth)  # relabelled by first member


def test_kmeans_schedule_stops_at_the_first_k_that_meets_d_max():
    # four points on a line 0.3 apart: K = 1 (diameter 0.9) fails, K = 2 ({0, 0.3}, {0.6, 0.9}) meets 0.5
    points = np.array([0.0, 0.3, 0.6, 0.9])
    distances = np.abs(points[:, None] - points[None])
    result = kmeans_schedule(distances, 0.5)
    assert len(result.medoids) == 2
    assert result.labels.tolist() == [0, 0, 1, 1]
    assert kmeans_schedule(distances, 1.0).labels.tolist() == [0, 0, 0, 0]


def test_single_plan_and_empty_library():
    for method in METHODS:
        one = cluster(np.zeros((1, 1)), method)
        assert one.labels.tolist() == [0] and one.medoids.tolist() == [0] and one.diameters.tolist() == [0.0]
        assert len(cluster(np.zeros((0, 0)), method).medoids) == 0
    with pytest.raises(ValueError, match="unknown clustering method"):
        cluster(np.zeros((1, 1)), "ward")
