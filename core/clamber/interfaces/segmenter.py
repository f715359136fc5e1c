"""Cutting a guiding torso path into segments, each planned by the method that suits it (Ch. V §5.7–5.9)."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

from clamber.interfaces.base import Strategy
import numpy as np

from clamber.model.types import Goal

#: The contact modes M of the guiding path (§5.3), by index.
CONTACT_MODES: tuple[str, ...] = ("feet", "feet_left_palm", "feet_right_palm", "all")
#: The methods a segment may be planned with: PFS (Ch. III) or retrieve-and-adapt (Ch. IV).
SEGMENT_METHODS: tuple[str, ...] = ("pfs", "ra")


@dataclass(frozen=True)
class GuidingPath:
    """An A* path over SE(2) × M (Eqs. 5.3–5.4).

    Attributes
    ----------
    poses
        ``(n, 3)`` torso cells ``(x, y, θ)`` (m, m, rad), start to goal.
    modes
        ``(n - 1,)`` index into :data:`CONTACT_MODES` of each edge ``i → i + 1``.
    traversability
        ``(n - 1,)`` Δg_tr = exp(−``|Γ+|_pred``) ∈ (0, 1] of each edge (the
        traversability cost of Eq. 5.3; high: hard for PFS).
    """

    poses: np.ndarray
    modes: np.ndarray
    traversability: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.poses)
        if np.shape(self.poses) != (n, 3) or np.shape(self.modes) != (n - 1,) \
                or np.shape(self.traversability) != (n - 1,):
            raise ValueError("GuidingPath: poses (n, 3), modes and traversability (n - 1,)")


@dataclass(frozen=True)
class Segment:
    """Edges ``start … end - 1`` of a guiding path (poses ``start`` to ``end``), one mode, one method.

    Attributes
    ----------
    start, end
        Pose indices into the path, ``start < end``.
    mode
        Index into :data:`CONTACT_MODES`: the contacts the segment's planner may use.
    method
        ``pfs`` or ``ra`` (RA where the mean, or max, Δg_tr ≥ T_tr = 0.3).
    goal
        The region the segment's plan must reach: the feet mid-point within
        ``radius`` (r_g = 0.2 m) of the torso cell ``end``'s position.
    """

    start: int
    end: int
    mode: int
    method: str
    goal: Goal


class Segmenter(Strategy, ABC):
    """Cuts a guiding path into segments (§5.9): at mode changes, then by Eq. 5.9 (``|ψ_i|`` ≥ N_seg = 5).

    Contract: the segments cover the path in order without gaps or overlaps
    (``segments[0].start == 0``, ``segments[i].end == segments[i + 1].start``,
    ``segments[-1].end == n - 1``), each spans one mode (``path.modes[start:end]``
    all equal ``mode``), each ``method`` is in :data:`SEGMENT_METHODS`. The
    order in which a planner runs them (Alg. 6) is the planner's.
    """

    @abstractmethod
    def segment(self, path: GuidingPath) -> list[Segment]:
        """The segments of ``path``, in path order."""
