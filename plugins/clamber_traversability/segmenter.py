"""Guiding-path segmentation (Ch. V §5.6, Eq. 5.9): cut at mode changes, then by traversability.

The transitions δ_i of a guiding path (Eq. 5.8) are first cut wherever the
contact mode changes (ψ_mm). A mode segment of at least ``split_from``
transitions (N_seg = 5 in the text; the released code splits only from 10) is
split further by Eq. 5.9,

    argmax_ψ Σ_i | Σ_{δ_j ∈ ψ[i]} Δg_tr(δ_j) − |ψ[i]| T_tr |   s.t. |ψ[i]| ≥ N_seg,

over its partitions ψ into runs of consecutive transitions, by full
enumeration as the text does (the partitions into parts of at least N_seg
are few for the paths of one room); past ``enumeration_limit`` partitions the
same optimum is found by dynamic programming over the cut positions (the
objective is a sum over segments). Each segment is planned by RA when its
mean (``decision: max``: its largest) Δg_tr reaches T_tr = 0.3, by PFS
otherwise, and must end in the goal region of radius r_g = 0.2 m about its
last torso cell.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from clamber.interfaces.base import StrategyConfig
from clamber.interfaces.options import option
from clamber.interfaces.segmenter import GuidingPath, Segment, Segmenter
from clamber.model.types import Goal


@dataclass
class Eq59Config(StrategyConfig):
    """Options of Eq. 5.9 (the text's values as defaults)."""

    name: str = "eq59"
    n_seg: int = option(5, ge=1)
    split_from: int | None = option(None, ge=1)
    t_tr: float = option(0.3, ge=0)
    decision: str = option("mean", choices=("mean", "max"))
    goal_radius: float = option(0.2, gt=0)
    enumeration_limit: int = option(200_000, ge=1)


def partition_count(length: int, n_seg: int) -> int:
    """How many ways ``length`` transitions split into runs of at least ``n_seg`` (1 for ``length`` < 2 n_seg)."""
    ways = [1] + [0] * length
    for total in range(1, length + 1):
        ways[total] = sum(ways[total - part] for part in range(n_seg, total + 1))
    return max(ways[length], 1)


def partitions(length: int, n_seg: int) -> Iterator[tuple[int, ...]]:
    """Every partition of ``range(length)`` into runs of ≥ ``n_seg``, as the tuple of its run ends."""
    if length < n_seg:
        yield (length,)
        return

    def runs(start: int) -> Iterator[tuple[int, ...]]:
        if start == length:
            yield ()
            return
        for end in range(start + n_seg, length + 1):
            if end == length or length - end >= n_seg:
                for rest in runs(end):
                    yield (end, *rest)

    yield from runs(0)


def objective(costs: np.ndarray, ends: tuple[int, ...], t_tr: float) -> float:
    """Eq. 5.9's objective of the runs ending at ``ends``."""
    starts = np.array((0, *ends[:-1]), dtype=np.intp)
    sums = np.add.reduceat(costs, starts) if len(costs) else np.zeros(0)
    lengths = np.diff(np.array((0, *ends), dtype=np.intp))
    return float(np.abs(sums - lengths * t_tr).sum())


def best_partition(costs: np.ndarray, n_seg: int, t_tr: float, limit: int = 200_000) -> tuple[int, ...]:
    """The run ends maximising Eq. 5.9 for one mode segment's Δg_tr ``costs`` (ties: fewest runs, earliest cuts)."""
    costs = np.asarray(costs, dtype=float)
    length = len(costs)
    if partition_count(length, n_seg) <= limit:
        best, best_value = (length,), -np.inf
        for ends in partitions(length, n_seg):
            value = objective(costs, ends, t_tr)
            if value > best_value + 1e-12 or (abs(value - best_value) <= 1e-12 and len(ends) < len(best)):
                best, best_value = ends, value
        return best
    prefix = np.r_[0.0, np.cumsum(costs - t_tr)]
    value = np.full(length + 1, -np.inf)
    runs = np.zeros(length + 1, dtype=int)
    parent = np.zeros(length + 1, dtype=int)
    value[0] = 0.0
    for end in range(n_seg, length + 1):
        for start in range(0, end - n_seg + 1):
            if not np.isfinite(value[start]):
                continue
            candidate = value[start] + abs(prefix[end] - prefix[start])
            if candidate > value[end] + 1e-12 or (abs(candidate - value[end]) <= 1e-12
                                                 and runs[start] + 1 < runs[end]):
                value[end], runs[end], parent[end] = candidate, runs[start] + 1, start
    ends, end = [], length
    while end > 0:
        ends.append(end)
        end = parent[end]
    return tuple(reversed(ends))


class Eq59Segmenter(Segmenter):
    """Mode cuts, then Eq. 5.9 by enumeration; RA where the mean (or max) Δg_tr ≥ T_tr (§5.6)."""

    Config = Eq59Config

    def segment(self, path: GuidingPath) -> list[Segment]:
        config: Eq59Config = self.config  # type: ignore[assignment]
        modes = np.asarray(path.modes)
        costs = np.asarray(path.traversability, dtype=float)
        if not len(modes):
            return []
        cuts = np.flatnonzero(modes[1:] != modes[:-1]) + 1
        bounds = np.r_[0, cuts, len(modes)].astype(int)
        split_from = config.split_from or config.n_seg
        segments: list[Segment] = []
        for start, end in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
            part = costs[start:end]
            ends = best_partition(part, config.n_seg, config.t_tr, config.enumeration_limit) \
                if end - start >= split_from else (end - start,)
            first = start
            for run_end in ends:
                last = start + run_end
                run = costs[first:last]
                level = run.mean() if config.decision == "mean" else run.max()
                segments.append(Segment(first, last, int(modes[first]), "ra" if level >= config.t_tr else "pfs",
                                        self._goal(path.poses[last])))
                first = last
        return segments

    def _goal(self, pose: np.ndarray) -> Goal:
        """The goal region about a torso cell, at the height of the highest foot surface under it (0 if none)."""
        config: Eq59Config = self.config  # type: ignore[assignment]
        found, heights = self.context.environment.index.project_down_batch(np.asarray(pose[:2])[None, :], 0.0,
                                                                          np.inf)
        z = float(heights[0]) if found[0] >= 0 else 0.0
        return Goal(np.array([float(pose[0]), float(pose[1]), z]), config.goal_radius)
