"""The surface-source interface: a reader of one kind of real geometry (issue 14).

A :class:`SurfaceSource` turns a file (a mesh, a point cloud, a height map, a
ROS bag…) into :class:`SceneGeometry`, the points and triangles that
``clamber surfaces`` extracts planar contact surfaces from. Sources register
through the ``clamber_surface_sources`` hook under a file suffix (``.obj``)
or a kind name (``kind=rosbag``).
"""
from __future__ import annotations

import abc
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np


@dataclass(frozen=True)
class SceneGeometry:
    """Geometry read from a file, world frame (m).

    Attributes
    ----------
    points
        Vertices of a mesh or points of a cloud (n×3).
    triangles
        Vertex indices of a mesh's faces (m×3), counter-clockwise seen from the
        free side; ``None`` for a point cloud.
    normals
        Per-point unit normals (n×3) when the file holds them, else ``None``.
    grid
        For a height map, ``(rows, cols)`` with ``points`` in row-major cell order.
    viewpoint
        Sensor position (3,) normals are turned towards, when known.
    """

    points: np.ndarray
    triangles: np.ndarray | None = None
    normals: np.ndarray | None = None
    grid: tuple[int, int] | None = None
    viewpoint: np.ndarray | None = None


class SurfaceSource(abc.ABC):
    """A reader of one input kind for ``clamber surfaces``."""

    @abc.abstractmethod
    def read(self, path: Path, options: Mapping[str, Any]) -> SceneGeometry:
        """Read ``path``; raise :class:`clamber.errors.InputError` naming it when it is bad input.

        ``options`` are the command's options (``resolution``, ``origin``,
        ``height_scale``…), defaults filled in.
        """
