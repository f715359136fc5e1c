"""The plan document's ``guiding_path`` block (SPEC §2 extension, additive; Ch. V §5.4–5.9).

A planner that follows a guiding torso path (``planner=segmented``) records it
in its plan so that pictures (``plot=``), ``clamber view`` and benchmarks can
show and count it; the core reads it here and knows no planner::

    "guiding_path": {
      "poses": [[x, y, θ], ...],                 # n torso cells (m, m, rad), start to goal; [] if none found
      "modes": ["feet", ...],                    # n - 1: the contact mode of each edge i → i + 1
      "traversability": [0.12, ...],             # n - 1: Δg_tr = exp(-|Γ+|_pred) of each edge
      "segments": [{"start": 0, "end": 7,        # pose indices, start ≤ end (0, 0 without poses)
                    "mode": "feet", "method": "pfs" | "ra",
                    "planned_by": "pfs" | "ra" | "pfs_fallback" | "pfs_bridge",   # optional
                    "stances": [first, last] | null,                              # optional
                    "status": "success" | ...}],                                  # optional
      "heat_map": {"origin": [x0, y0],           # optional: the centre of cell values[0][0]
                   "resolution": 0.15,           # cell (col, row) at origin + (col, row) · resolution
                   "values": [[...], ...]}       # rows along y, columns along x; null where invalid
    }

Modes are :data:`clamber.interfaces.segmenter.CONTACT_MODES` by name, methods
:data:`~clamber.interfaces.segmenter.SEGMENT_METHODS`. A malformed block is an
:class:`~clamber.errors.InputError` naming the field (exit status 2).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from clamber.formats.plan_reader import FieldReader
from clamber.interfaces.segmenter import CONTACT_MODES, SEGMENT_METHODS

#: Who planned a segment: its method, PFS after RA failed (Alg. 6), or a PFS bridge between two RA segments (§5.9).
PLANNED_BY: tuple[str, ...] = ("pfs", "ra", "pfs_fallback", "pfs_bridge")

__all__ = ["PLANNED_BY", "GuidingPathBlock", "HeatMap", "PathSegmentRecord", "read_guiding_path"]


@dataclass(frozen=True)
class PathSegmentRecord:
    """One planned segment: poses ``start … end`` of the path, its mode and method, who planned it."""

    start: int
    end: int
    mode: str
    method: str
    planned_by: str
    stances: tuple[int, int] | None
    status: str | None


@dataclass(frozen=True)
class HeatMap:
    """Predicted traversability on the torso grid: ``values[row, col]`` at ``origin + (col, row) · resolution``."""

    origin: np.ndarray
    resolution: float
    values: np.ndarray   # (rows, cols), NaN where invalid

    def extent(self) -> tuple[float, float, float, float]:
        """``(left, right, bottom, top)`` of the cells' outer edges, for an image."""
        rows, cols = self.values.shape
        half = 0.5 * self.resolution
        return (float(self.origin[0] - half), float(self.origin[0] + (cols - 1) * self.resolution + half),
                float(self.origin[1] - half), float(self.origin[1] + (rows - 1) * self.resolution + half))


@dataclass(frozen=True)
class GuidingPathBlock:
    """A checked ``guiding_path`` block."""

    poses: np.ndarray            # (n, 3)
    modes: tuple[str, ...]       # n - 1
    traversability: np.ndarray   # (n - 1,)
    segments: tuple[PathSegmentRecord, ...]
    heat_map: HeatMap | None


def _choice(r: FieldReader, value: Any, choices: tuple[str, ...], name: str) -> str:
    text = r.text(value, name)
    if text not in choices:
        raise r.fail(f"{name} is {text!r}; expected one of {', '.join(choices)}")
    return text


def _segment(r: FieldReader, raw: Any, n: int, plan_stances: list[Any], where: str) -> PathSegmentRecord:
    seg = r.mapping(raw, where)
    for key in ("start", "end", "mode", "method"):
        if key not in seg:
            raise r.fail(f"{where}.{key} is missing")
    start, end = r.integer(seg["start"], f"{where}.start"), r.integer(seg["end"], f"{where}.end")
    last = max(n - 1, 0)
    if not 0 <= start <= end <= last:
        raise r.fail(f"{where}: start {start}, end {end} must satisfy 0 ≤ start ≤ end ≤ {last} (the last pose)")
    method = _choice(r, seg["method"], SEGMENT_METHODS, f"{where}.method")
    planned_by = method if seg.get("planned_by") is None else _choice(r, seg["planned_by"], PLANNED_BY,
                                                                      f"{where}.planned_by")
    stances = None
    if seg.get("stances") is not None:
        pair = r.list(seg["stances"], f"{where}.stances")
        if len(pair) != 2:
            raise r.fail(f"{where}.stances must be [first, last], got {len(pair)} entries")
        stances = (r.integer(pair[0], f"{where}.stances[0]"), r.integer(pair[1], f"{where}.stances[1]"))
        count = len(plan_stances)
        if not 0 <= stances[0] <= stances[1] < max(count, 1):
            raise r.fail(f"{where}.stances {list(stances)} must satisfy 0 ≤ first ≤ last < {count} "
                         "(the plan's stances)")
    status = None if seg.get("status") is None else r.text(seg["status"], f"{where}.status")
    return PathSegmentRecord(start, end, _choice(r, seg["mode"], CONTACT_MODES, f"{where}.mode"), method,
                             planned_by, stances, status)


def _heat_map(r: FieldReader, raw: Any) -> HeatMap:
    heat = r.mapping(raw, "guiding_path.heat_map")
    origin = r.vector(heat.get("origin"), 2, "guiding_path.heat_map.origin")
    resolution = r.number(heat.get("resolution"), "guiding_path.heat_map.resolution")
    if resolution <= 0:
        raise r.fail(f"guiding_path.heat_map.resolution must be positive, got {resolution!r}")
    rows = r.list(heat.get("values"), "guiding_path.heat_map.values")
    if not rows:
        raise r.fail("guiding_path.heat_map.values is empty")
    width = len(r.list(rows[0], "guiding_path.heat_map.values[0]"))
    values = np.full((len(rows), width), np.nan)
    for i, row in enumerate(rows):
        name = f"guiding_path.heat_map.values[{i}]"
        if len(r.list(row, name)) != width or width == 0:
            raise r.fail(f"{name} has {len(row)} values; every row needs the same non-zero count ({width})")
        for j, value in enumerate(row):
            if value is not None:
                values[i, j] = r.number(value, f"{name}[{j}]")
    return HeatMap(origin, resolution, values)


def read_guiding_path(document: Mapping[str, Any], source: str = "plan") -> GuidingPathBlock | None:
    """The checked ``guiding_path`` block of a plan document, or ``None`` when it has none."""
    raw = document.get("guiding_path")
    if raw is None:
        return None
    r = FieldReader(source)
    block = r.mapping(raw, "guiding_path")
    poses = r.series(block.get("poses"), 3, "guiding_path.poses")
    n = len(poses)
    edges = max(n - 1, 0)   # no poses: no guiding path was found (the whole problem planned in one segment)
    modes = r.list(block.get("modes"), "guiding_path.modes")
    costs = r.list(block.get("traversability"), "guiding_path.traversability")
    for name, values in (("modes", modes), ("traversability", costs)):
        if len(values) != edges:
            raise r.fail(f"guiding_path.{name} has {len(values)} entries; expected {edges} (one per edge)")
    mode_names = tuple(_choice(r, m, CONTACT_MODES, f"guiding_path.modes[{i}]") for i, m in enumerate(modes))
    traversability = np.array([r.number(c, f"guiding_path.traversability[{i}]") for i, c in enumerate(costs)])
    plan_stances = document.get("stances") if isinstance(document.get("stances"), list) else []
    segments = tuple(_segment(r, s, n, plan_stances, f"guiding_path.segments[{k}]")
                     for k, s in enumerate(r.list(block.get("segments", []), "guiding_path.segments")))
    for k in range(1, len(segments)):
        if segments[k].start < segments[k - 1].start:
            raise r.fail(f"guiding_path.segments[{k}] starts at pose {segments[k].start}, before "
                         f"segments[{k - 1}] ({segments[k - 1].start}): segments are listed in path order")
    heat = None if block.get("heat_map") is None else _heat_map(r, block["heat_map"])
    return GuidingPathBlock(poses, mode_names, traversability, segments, heat)
