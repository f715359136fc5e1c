"""The plan's ``guiding_path`` block (:mod:`clamber.formats.guiding_path`) in ``plot=`` pictures.

Top view: the predicted traversability cost Δg_tr as a heat map (``heat_map``, under the
path, semi-transparent; no cell where invalid), the torso path (Ch. V §5.4) as
one line per edge coloured by its contact mode, and a diamond at each segment
boundary (§5.9) labelled with the segment's number and method (``PFS``/``RA``,
with ``fallback``/``bridge`` where PFS planned it after RA failed or between
two RA segments, Alg. 6). 3-D view: the same path coloured by mode, drawn on
the highest surface below each pose, 5 cm above it. Every artist carries a
``gid`` (``guiding_path``, ``guiding_path_heat_map``, ``guiding_path_segments``)
so that tests and tools can find it.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from clamber.formats.guiding_path import GuidingPathBlock
from clamber.model.types import Environment

__all__ = ["MODE_COLOURS", "HEAT_MAP_CMAP", "draw_guiding_path", "guiding_path_legend", "path_heights"]

#: One colour per contact mode (CONTACT_MODES): the palms' colours follow the hands' (plot.EE_COLOURS).
MODE_COLOURS: dict[str, str] = {
    "feet": "#00a0a0",             # teal
    "feet_left_palm": "#1f5fd0",   # blue, as the left hand
    "feet_right_palm": "#e0009a",  # magenta
    "all": "#5a2d91",              # dark violet
}
HEAT_MAP_CMAP = "YlOrRd"
_BOUNDARY_FACE, _BOUNDARY_EDGE = "#ffffff", "#111111"
_LIFT = 0.05


def _segment_label(k: int, method: str, planned_by: str) -> str:
    label = f"{k}: {method.upper()}"
    if planned_by != method:
        label += " → " + planned_by.replace("pfs_", "PFS ")
    return label


def path_heights(environment: Environment, xy: np.ndarray) -> np.ndarray:
    """The highest surface below each ``(x, y)`` point (the goal's height where none is)."""
    fallback = float(np.asarray(environment.goal.position, dtype=float)[2])
    out = np.full(len(xy), fallback)
    for i, (x, y) in enumerate(xy):
        hits = environment.index.project_down(float(x), float(y))
        if hits:
            out[i] = float(hits[0].distance)
    return out


def draw_guiding_path(top: Any, ax3: Any, block: GuidingPathBlock, environment: Environment) -> Any:
    """Draw ``block`` on the top view ``top`` and the 3-D view ``ax3``; return the heat map image (or None)."""
    from matplotlib import patheffects
    from matplotlib.collections import LineCollection
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    image = None
    if block.heat_map is not None:
        heat = block.heat_map
        image = top.imshow(np.ma.masked_invalid(heat.values), origin="lower", extent=heat.extent(),
                           cmap=HEAT_MAP_CMAP, alpha=0.55, interpolation="nearest", zorder=2.5,
                           aspect="equal")
        image.set_gid("guiding_path_heat_map")
    poses = block.poses
    if len(poses) > 1:
        edges = np.stack([poses[:-1, :2], poses[1:, :2]], axis=1)
        colours = [MODE_COLOURS[m] for m in block.modes]
        path = LineCollection(list(edges), colors=colours, linewidths=2.6, zorder=8.5, capstyle="round")
        path.set_gid("guiding_path")
        top.add_collection(path)
        z = path_heights(environment, poses[:, :2]) + _LIFT
        edges3 = np.stack([np.column_stack([poses[:-1, :2], z[:-1]]), np.column_stack([poses[1:, :2], z[1:]])],
                          axis=1)
        path3 = Line3DCollection(list(edges3), colors=colours, linewidths=2.2, zorder=8)
        path3.set_gid("guiding_path")
        ax3.add_collection3d(path3)
    if block.segments and len(poses):
        at = [s.start for s in block.segments] + [block.segments[-1].end]
        markers = top.plot(poses[at, 0], poses[at, 1], linestyle="none", marker="D", markersize=7,
                           markerfacecolor=_BOUNDARY_FACE, markeredgecolor=_BOUNDARY_EDGE, zorder=9.5)
        markers[0].set_gid("guiding_path_segments")
        outline = [patheffects.withStroke(linewidth=2.2, foreground="white")]
        for k, s in enumerate(block.segments):
            text = top.text(poses[s.start, 0], poses[s.start, 1] + 0.12, _segment_label(k, s.method, s.planned_by),
                            fontsize=8, ha="center", va="bottom", color=MODE_COLOURS[s.mode], fontweight="bold",
                            zorder=10, path_effects=outline)
            text.set_gid("guiding_path_segments")
    return image


def guiding_path_legend(block: GuidingPathBlock) -> list[Any]:
    """Legend entries: one per mode the path uses, the segment boundaries."""
    from matplotlib.lines import Line2D

    handles: list[Any] = [Line2D([], [], color=MODE_COLOURS[m], linewidth=2.6,
                                 label=f"guiding path: {m.replace('_', ' ')}")
                          for m in MODE_COLOURS if m in block.modes]
    if block.segments and len(block.poses):
        handles.append(Line2D([], [], linestyle="none", marker="D", markerfacecolor=_BOUNDARY_FACE,
                              markeredgecolor=_BOUNDARY_EDGE, label="segment boundary (method)"))
    return handles
