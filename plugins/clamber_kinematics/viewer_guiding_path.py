"""The plan's ``guiding_path`` block (Ch. V; :mod:`clamber.formats.guiding_path`) in ``clamber view``.

Under ``/guiding_path`` in the scene tree (so the viewer's controls can hide
it): each torso-path edge as a thin bar 5 cm above the highest surface below
it, coloured by its contact mode (the colours of ``plot=`` pictures,
:data:`clamber.app.plot_guiding_path.MODE_COLOURS`); a sphere at each segment
boundary, white where PFS planned the segment, black where RA did (named
``segment_<k>_<planned_by>``); and the predicted-traversability heat map as one
translucent mesh of the valid cells (YlOrRd, as in the pictures), 2 cm above
the surfaces. A plan without the block shows none of it.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from clamber.app.plot_guiding_path import HEAT_MAP_CMAP, MODE_COLOURS, path_heights
from clamber.formats.guiding_path import GuidingPathBlock, read_guiding_path

__all__ = ["add_guiding_path"]

_BAR = (0.03, 0.012)   # width, height (m)
_BOUNDARY_RADIUS = 0.05
_PLANNER_COLOURS = {"ra": 0x111111}   # every PFS variant: white
_PFS_COLOUR = 0xFFFFFF


def _rgb(hex_colour: str) -> int:
    return int(hex_colour.lstrip("#"), 16)


def _pose(yaw: float, position: np.ndarray) -> np.ndarray:
    matrix = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    matrix[:2, :2] = [[c, -s], [s, c]]
    matrix[:3, 3] = position
    return matrix


def _heat_map(scene: Any, block: GuidingPathBlock, environment: Any) -> int:
    """The valid cells as one vertex-coloured mesh; returns the number of cells drawn."""
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

    heat = block.heat_map
    if heat is None:
        return 0
    rows, cols = np.nonzero(np.isfinite(heat.values))
    if not len(rows):
        return 0
    values = heat.values[rows, cols]
    centres = np.column_stack([heat.origin[0] + cols * heat.resolution, heat.origin[1] + rows * heat.resolution])
    z = path_heights(environment, centres) + 0.02
    half = 0.5 * heat.resolution
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    vertices = np.concatenate([np.column_stack([centres + c, z]) for c in corners], axis=0)   # (4n, 3)
    n = len(centres)
    k = np.arange(n)
    faces = np.concatenate([np.column_stack([k, k + n, k + 2 * n]), np.column_stack([k, k + 2 * n, k + 3 * n])])
    colour = colormaps[HEAT_MAP_CMAP](Normalize(float(values.min()), float(values.max()) or 1.0)(values))[:, :3]
    g = scene.geometry
    scene.add(g.TriangularMeshGeometry(vertices.astype(np.float32), faces.astype(np.uint32),
                                       color=np.tile(colour, (4, 1)).astype(np.float32)),
              g.MeshLambertMaterial(vertexColors=True, opacity=0.55, transparent=True), None,
              "guiding_path", "heat_map")
    return n


def add_guiding_path(scene: Any, document: dict[str, Any], environment: Any) -> str | None:
    """Add the block's path, segment boundaries and heat map to ``scene``; a summary, or None without a block."""
    block = read_guiding_path(document)
    if block is None:
        return None
    g = scene.geometry
    poses = block.poses
    if len(poses) > 1:
        z = path_heights(environment, poses[:, :2]) + 0.05
        for k, mode in enumerate(block.modes):
            a, b = np.append(poses[k, :2], z[k]), np.append(poses[k + 1, :2], z[k + 1])
            step = b - a
            length = float(np.linalg.norm(step[:2]))
            scene.add(g.Box([max(length, 1e-3), _BAR[0], _BAR[1]]),
                      g.MeshLambertMaterial(color=_rgb(MODE_COLOURS[mode])),
                      _pose(math.atan2(step[1], step[0]), 0.5 * (a + b)), "guiding_path", f"edge_{k:03d}")
    if len(poses):
        z = path_heights(environment, poses[:, :2]) + 0.05
        for k, s in enumerate(block.segments):
            colour = _PLANNER_COLOURS.get(s.planned_by, _PFS_COLOUR)
            scene.add(g.Sphere(_BOUNDARY_RADIUS), g.MeshLambertMaterial(color=colour),
                      _pose(0.0, np.append(poses[s.start, :2], z[s.start])), "guiding_path",
                      f"segment_{k:02d}_{s.planned_by}")
    cells = _heat_map(scene, block, environment)
    return (f"guiding path of {len(poses)} torso cells, {len(block.segments)} segments"
            + (f", heat map of {cells} cells" if cells else ""))
