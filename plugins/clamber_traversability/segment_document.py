"""The ``guiding_path`` block of a segmented plan's document (docs/formats.md, "Extension: guiding path").

``planner=segmented`` (:mod:`.segmented`) records the guiding torso path it
followed (§5.4), its segments (§5.6) with the planner that produced each and
the plan stances it covers, and a heat map of the predicted traversability
cost Δg_tr = exp(−``|Γ+|_pred``) (Eq. 5.3) for pictures and ``clamber view``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from clamber.interfaces.segmenter import CONTACT_MODES, GuidingPath
from clamber_traversability.guiding_path import GuidingPathPlanner


@dataclass(frozen=True)
class SegmentRecord:
    """One planned segment: guiding path poses ``start … end`` in ``mode`` (a CONTACT_MODES index), the
    segmenter's ``method``, the planner that ran (``pfs``, ``ra``, ``pfs_fallback``, ``pfs_bridge``), the plan
    stances ``first … last`` it produced (``first == last``: none) and its planner's status."""

    start: int
    end: int
    mode: int
    method: str
    planned_by: str
    first: int
    last: int
    status: str

    def document(self) -> dict[str, Any]:
        return {"start": self.start, "end": self.end, "mode": CONTACT_MODES[self.mode], "method": self.method,
                "planned_by": self.planned_by, "stances": [self.first, self.last], "status": self.status}


def _short(value: float) -> float:
    """A float to 4 significant digits (the heat map's values span tens of decades)."""
    return float(f"{value:.4g}")


def heat_map(planner: GuidingPathPlanner) -> dict[str, Any]:
    """Per XY cell of the torso grid the smallest Δg_tr over headings, directions and the modes allowed there;
    ``values`` rows are y, columns x, ``None`` where no window of the cell is valid (``|Γ|`` = 0)."""
    grid = planner.grid
    nx, ny = grid.shape
    cost = np.where(planner.allowed[:, None, :], planner.cost, np.inf).min(axis=(1, 2))   # (N,)
    cost = np.where(planner.valid, cost, np.inf).reshape(nx, ny, len(grid.headings)).min(axis=2)
    values = [[_short(v) if np.isfinite(v) else None for v in row] for row in cost.T.tolist()]
    return {"origin": [float(grid.lower[0]), float(grid.lower[1])], "resolution": float(grid.resolution),
            "values": values}


def guiding_path_document(path: GuidingPath | None, records: list[SegmentRecord],
                          heat: dict[str, Any]) -> dict[str, Any]:
    """The ``guiding_path`` block: poses, the mode and Δg_tr of each edge, the segments and the heat map
    (no poses when no guiding path was found)."""
    poses = [] if path is None else [[float(v) for v in pose] for pose in path.poses]
    modes = [] if path is None else [CONTACT_MODES[int(m)] for m in path.modes]
    costs = [] if path is None else [float(c) for c in path.traversability]
    return {"poses": poses, "modes": modes, "traversability": costs,
            "segments": [r.document() for r in records], "heat_map": heat}


__all__ = ["SegmentRecord", "guiding_path_document", "heat_map"]
