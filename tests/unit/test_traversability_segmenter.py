"""Eq. 5.9 segmentation (Ch. V §5.6) of clamber_traversability's ``eq59`` segmenter."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from clamber.interfaces import GuidingPath
from clamber.testing.traversability import open_floor_context
from clamber_traversability.segmenter import Eq59Segmenter, best_partition, objective, partition_count, partitions


def brute_force(costs: np.ndarray, n_seg: int, t_tr: float) -> float:
    """The Eq. 5.9 optimum over every subset of the cut positions 1 … L − 1 (independent of the enumeration)."""
    length = len(costs)
    best = -math.inf
    for count in range(length):
        for cuts in itertools.combinations(range(1, length), count):
            bounds = (0, *cuts, length)
            if any(b - a < n_seg for a, b in zip(bounds, bounds[1:])) and len(bounds) > 2:
                continue
            value = sum(abs(costs[a:b].sum() - (b - a) * t_tr) for a, b in zip(bounds, bounds[1:]))
            best = max(best, value)
    return best


def test_partition_count_matches_the_enumeration() -> None:
    for length in range(0, 23):
        listed = list(partitions(length, 5))
        assert len(listed) == partition_count(length, 5)
        assert all(ends[-1] == length for ends in listed)
        for ends in listed:
            runs = np.diff((0, *ends))
            assert len(ends) == 1 or np.all(runs >= 5)
    # 15 = 15, 5+10, 6+9, 7+8, 8+7, 9+6, 10+5, 5+5+5
    assert partition_count(9, 5) == 1 and partition_count(10, 5) == 2 and partition_count(15, 5) == 8


@pytest.mark.parametrize("seed", range(12))
def test_enumeration_finds_the_brute_force_optimum_and_respects_n_seg(seed: int) -> None:
    rng = np.random.default_rng(seed)
    length = int(rng.integers(5, 17))
    # runs of easy (Δg_tr ≈ 0) and hard (Δg_tr ≈ 0.8) transitions
    costs = np.repeat(rng.choice([0.02, 0.8], 6), rng.integers(1, 7, 6))[:length]
    costs = np.pad(costs, (0, length - len(costs)), constant_values=0.02) + rng.uniform(0, 0.05, length)
    for n_seg in (3, 5):
        ends = best_partition(costs, n_seg, 0.3)
        runs = np.diff((0, *ends))
        assert ends[-1] == length and (len(runs) == 1 or np.all(runs >= n_seg))
        assert objective(costs, ends, 0.3) == pytest.approx(brute_force(costs, n_seg, 0.3), abs=1e-9)
        dynamic = best_partition(costs, n_seg, 0.3, limit=1)   # the dynamic programme past the limit
        assert objective(costs, dynamic, 0.3) == pytest.approx(brute_force(costs, n_seg, 0.3), abs=1e-9)


def test_a_known_optimum() -> None:
    # 6 easy then 6 hard transitions: the cut between them is worth 6 * 0.3 + 6 * 0.5 = 4.8, one run only 1.2
    costs = np.array([0.0] * 6 + [0.8] * 6)
    assert best_partition(costs, 5, 0.3) == (6, 12)
    assert objective(costs, (6, 12), 0.3) == pytest.approx(4.8)
    assert best_partition(costs, 7, 0.3) == (12,)     # no split leaves two runs of 7


def path(modes: list[int], costs: list[float]) -> GuidingPath:
    n = len(modes)
    poses = np.column_stack([0.15 * np.arange(n + 1), np.zeros(n + 1), np.zeros(n + 1)])
    return GuidingPath(poses, np.array(modes), np.array(costs))


def test_segments_cut_at_mode_changes_then_by_traversability() -> None:
    segmenter = Eq59Segmenter(Eq59Segmenter.Config(), open_floor_context())
    # feet: 6 easy + 6 hard; then left palm: 3 hard (too short to split); then feet: 4 easy
    modes = [0] * 12 + [1] * 3 + [0] * 4
    costs = [0.01] * 6 + [0.9] * 6 + [0.9] * 3 + [0.01] * 4
    segments = segmenter.segment(path(modes, costs))
    assert [(s.start, s.end, s.mode, s.method) for s in segments] == \
        [(0, 6, 0, "pfs"), (6, 12, 0, "ra"), (12, 15, 1, "ra"), (15, 19, 0, "pfs")]
    assert all(s.goal.radius == 0.2 for s in segments)
    assert np.allclose(segments[1].goal.position, [0.15 * 12, 0.0, 0.0])   # on the floor under cell 12


def test_mean_and_max_decisions_differ_on_a_spike() -> None:
    context = open_floor_context()
    spiky = path([0] * 8, [0.05, 0.05, 0.05, 0.95, 0.05, 0.05, 0.05, 0.05])
    mean = Eq59Segmenter(Eq59Segmenter.Config(), context).segment(spiky)
    high = Eq59Segmenter(Eq59Segmenter.Config(decision="max"), context).segment(spiky)
    assert [(s.start, s.end, s.method) for s in mean] == [(0, 8, "pfs")]
    assert [(s.start, s.end, s.method) for s in high] == [(0, 8, "ra")]


def test_the_released_code_splits_only_from_ten_transitions() -> None:
    context = open_floor_context()
    split = path([0] * 9, [0.0] * 5 + [0.9] * 4)   # 9 transitions: 5 easy + 4 hard (runs ≥ 5 impossible anyway)
    assert len(Eq59Segmenter(Eq59Segmenter.Config(n_seg=4), context).segment(split)) == 2
    assert len(Eq59Segmenter(Eq59Segmenter.Config(n_seg=4, split_from=10), context).segment(split)) == 1
