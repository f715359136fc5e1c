"""The builtin surface sources of ``clamber surfaces``: meshes, point clouds and height maps.

Each reader returns :class:`~clamber.interfaces.surface_source.SceneGeometry`
and raises :class:`~clamber.errors.InputError` naming the file for a file that
does not parse, an empty cloud, NaNs, or a height map without its resolution.
"""
from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from clamber.errors import InputError
from clamber.interfaces.surface_source import SceneGeometry, SurfaceSource
from clamber.surfaces.grid import grid_points

#: what trimesh's parsers raise on a malformed file (it has no exception of its own)
PARSE_ERRORS = (ValueError, KeyError, IndexError, TypeError, AttributeError, struct.error, zlib.error,
                UnicodeDecodeError, EOFError)


def checked_points(points: Any, path: Path, what: str = "points") -> np.ndarray:
    """``points`` as a finite (n×3) float array, n ≥ 3, else bad input naming ``path``."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"{what} must be an N x 3 array, got shape {points.shape}", str(path))
    if len(points) < 3:
        raise InputError(f"the cloud is empty ({len(points)} {what})", str(path))
    if not np.all(np.isfinite(points)):
        raise InputError(f"{int((~np.isfinite(points)).any(axis=1).sum())} {what} hold NaN or inf", str(path))
    return points


class MeshSource(SurfaceSource):
    """A triangle mesh (OBJ, STL, PLY, GLB, OFF) read by trimesh; a PLY without faces is a cloud."""

    def read(self, path: Path, options: Mapping[str, Any]) -> SceneGeometry:
        import trimesh

        try:
            loaded = trimesh.load(str(path), force=None, process=False)
        except PARSE_ERRORS as exc:
            raise InputError(f"not a readable mesh ({type(exc).__name__}: {exc})", str(path)) from None
        if isinstance(loaded, trimesh.Scene):
            meshes = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)] if loaded.geometry else []
            loaded = trimesh.util.concatenate(meshes) if meshes else trimesh.points.PointCloud(np.zeros((0, 3)))
        if isinstance(loaded, trimesh.points.PointCloud):
            return SceneGeometry(checked_points(loaded.vertices, path))
        if not isinstance(loaded, trimesh.Trimesh):
            raise InputError(f"not a mesh or a point cloud ({type(loaded).__name__})", str(path))
        if len(loaded.faces) == 0:
            return SceneGeometry(checked_points(loaded.vertices, path))
        return SceneGeometry(checked_points(loaded.vertices, path, "vertices"),
                             np.asarray(loaded.faces, dtype=np.int64))


class PcdSource(SurfaceSource):
    """A PCD point cloud (``DATA ascii``, fields x y z and optionally normal_x/y/z)."""

    def read(self, path: Path, options: Mapping[str, Any]) -> SceneGeometry:
        try:
            lines = path.read_text(encoding="ascii").splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"not a readable ASCII PCD file ({exc})", str(path)) from None
        header: dict[str, list[str]] = {}
        for number, line in enumerate(lines):
            words = line.split()
            if words and not words[0].startswith("#"):
                header[words[0].upper()] = words[1:]
                if words[0].upper() == "DATA":
                    break
        else:
            raise InputError("not a PCD file (no DATA line)", str(path))
        if header.get("DATA") != ["ascii"] or "FIELDS" not in header:
            raise InputError(f"only 'DATA ascii' PCD files with FIELDS are read, got DATA {header.get('DATA')}",
                             str(path))
        fields = header["FIELDS"]
        if not {"x", "y", "z"} <= set(fields):
            raise InputError(f"PCD FIELDS {fields} lack x y z", str(path))
        try:
            table = np.loadtxt(lines[number + 1:], dtype=float, ndmin=2)
        except ValueError as exc:
            raise InputError(f"PCD data do not parse ({exc})", str(path)) from None
        if table.size == 0:
            raise InputError("the cloud is empty (0 points)", str(path))
        if table.shape[1] != len(fields):
            raise InputError(f"PCD rows have {table.shape[1]} values for {len(fields)} FIELDS", str(path))
        column = {name: i for i, name in enumerate(fields)}
        points = checked_points(table[:, [column["x"], column["y"], column["z"]]], path)
        normals = None
        if {"normal_x", "normal_y", "normal_z"} <= set(fields):
            normals = checked_points(table[:, [column[f"normal_{a}"] for a in "xyz"]], path, "normals")
        return SceneGeometry(points, normals=normals)


def heightmap_geometry(heights: np.ndarray, path: Path, options: Mapping[str, Any]) -> SceneGeometry:
    """Cell centres of a height map ``heights[row, col]`` (row along +y, col along +x from ``origin``)."""
    resolution = options.get("resolution")
    if resolution is None:
        raise InputError("a height map needs its cell size: give resolution=<metres per cell>", str(path))
    if heights.ndim != 2 or min(heights.shape) < 2:
        raise InputError(f"a height map must be a 2-D array of at least 2 x 2 cells, got {heights.shape}",
                         str(path))
    if not np.all(np.isfinite(heights)):
        raise InputError(f"{int((~np.isfinite(heights)).sum())} height map cells hold NaN or inf", str(path))
    origin = np.asarray(options.get("origin") or [0.0, 0.0, 0.0], dtype=float)
    if origin.shape != (3,):
        raise InputError(f"origin must be [x, y, z], got {options.get('origin')}", str(path))
    return SceneGeometry(grid_points(heights, float(resolution), origin), grid=heights.shape)


class NpySource(SurfaceSource):
    """An NPY array: a cloud N×3 (N×6 with normals), or a height map when ``resolution=`` is given."""

    def read(self, path: Path, options: Mapping[str, Any]) -> SceneGeometry:
        try:
            array = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError) as exc:
            raise InputError(f"not a readable .npy array ({exc})", str(path)) from None
        if not np.issubdtype(array.dtype, np.number):
            raise InputError(f"the array holds {array.dtype}, not numbers", str(path))
        if options.get("resolution") is not None:
            return heightmap_geometry(array.astype(float), path, options)
        if array.ndim != 2 or array.shape[1] not in (3, 6):
            raise InputError(f"a cloud is N x 3 or N x 6 (with normals), got shape {array.shape}; "
                             f"a height map needs resolution=", str(path))
        points = checked_points(array[:, :3], path)
        normals = checked_points(array[:, 3:], path, "normals") if array.shape[1] == 6 else None
        return SceneGeometry(points, normals=normals)


class PngHeightmapSource(SurfaceSource):
    """A 16-bit grayscale PNG height map: height = value × ``height_scale`` (m), needs ``resolution=``."""

    def read(self, path: Path, options: Mapping[str, Any]) -> SceneGeometry:
        from PIL import Image, UnidentifiedImageError

        try:
            with Image.open(path) as image:
                heights = np.asarray(image, dtype=float)
        except (OSError, UnidentifiedImageError, ValueError) as exc:
            raise InputError(f"not a readable PNG image ({exc})", str(path)) from None
        if heights.ndim != 2:
            raise InputError(f"a height map PNG must be single-channel, got shape {heights.shape}", str(path))
        return heightmap_geometry(heights * float(options["height_scale"]), path, options)


#: the builtin sources by suffix, registered by :mod:`clamber.builtin` through ``clamber_surface_sources``
BUILTIN_SOURCES: dict[str, type[SurfaceSource]] = {
    ".obj": MeshSource, ".stl": MeshSource, ".ply": MeshSource, ".glb": MeshSource, ".gltf": MeshSource,
    ".off": MeshSource, ".pcd": PcdSource, ".npy": NpySource, ".png": PngHeightmapSource,
}
