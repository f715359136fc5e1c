"""Mesh obstacles in environment files (SPEC §1 extension): ``obstacles[i] = {mesh: …}``.

What surface extraction leaves out of the contact surfaces stays an obstacle,
as its actual triangles: inline ``{mesh: {vertices: [[x, y, z], …], triangles:
[[i, j, k], …]}}`` or ``{mesh: {file: PATH}}`` (any format trimesh reads, the
path relative to the environment file). Every defect — an empty mesh, an index
out of range, a number that is not finite, a degenerate triangle, a file that
cannot be read — is an :class:`~clamber.errors.InputError` naming the file and
the field; nothing is repaired (trimesh loads with ``process=False``).
"""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from clamber.errors import InputError
from clamber.model.types import MeshObstacle

DEGENERATE_AREA = 1e-12
"""m²: a triangle of less area (collinear or repeated vertices) is rejected."""
MAGNITUDE_LIMIT = 1e6   # as clamber.formats.environment.MAGNITUDE_LIMIT


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _vertices(raw: Any, field: str, source: str) -> np.ndarray:
    if not isinstance(raw, (list, tuple, np.ndarray)) or len(raw) == 0:
        raise InputError(f"{field} must be a non-empty list of [x, y, z] points (the mesh is empty)", source)
    for j, point in enumerate(raw):
        if not isinstance(point, (list, tuple, np.ndarray)) or len(point) != 3 or any(
                isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) for v in point):
            raise InputError(f"{field}[{j}] must be a list of 3 numbers, got {_short(point)}", source)
    vertices = np.asarray(raw, dtype=float).reshape(-1, 3)
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if len(bad):
        raise InputError(f"{field}[{bad[0]}] is not finite ({vertices[bad[0]].tolist()})", source)
    bad = np.flatnonzero((np.abs(vertices) > MAGNITUDE_LIMIT).any(axis=1))
    if len(bad):
        raise InputError(f"{field}[{bad[0]}] is out of range (the limit is {MAGNITUDE_LIMIT:g})", source)
    return vertices


def _triangles(raw: Any, count: int, field: str, source: str) -> np.ndarray:
    if not isinstance(raw, (list, tuple, np.ndarray)) or len(raw) == 0:
        raise InputError(f"{field} must be a non-empty list of [i, j, k] vertex indices (the mesh is empty)",
                         source)
    for t, triangle in enumerate(raw):
        if not isinstance(triangle, (list, tuple, np.ndarray)) or len(triangle) != 3 or any(
                isinstance(v, bool) or not isinstance(v, (int, np.integer)) for v in triangle):
            raise InputError(f"{field}[{t}] must be a list of 3 integer vertex indices, got {_short(triangle)}",
                             source)
    triangles = np.asarray(raw, dtype=np.int64).reshape(-1, 3)
    bad = np.flatnonzero(((triangles < 0) | (triangles >= count)).any(axis=1))
    if len(bad):
        raise InputError(f"{field}[{bad[0]}] = {triangles[bad[0]].tolist()}: vertex index out of range "
                         f"(the mesh has {count} vertices)", source)
    return triangles.astype(np.int32)


def _reject_degenerate(vertices: np.ndarray, triangles: np.ndarray, field: str, source: str) -> None:
    corners = vertices[triangles]
    areas = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    bad = np.flatnonzero(areas < DEGENERATE_AREA)
    if len(bad):
        raise InputError(f"{field}[{bad[0]}] = {triangles[bad[0]].tolist()} is degenerate "
                         f"(area {areas[bad[0]]:.1e} m^2: repeated or collinear vertices)", source)


def _read_file(value: Any, field: str, source: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a mesh file (relative paths from the environment file's folder)."""
    import trimesh

    if not isinstance(value, str) or not value:
        raise InputError(f"{field} must be a file path, got {_short(value)}", source)
    path = Path(value)
    if not path.is_absolute():
        path = Path(source).parent / path
    if not path.is_file():
        raise InputError(f"{field}: cannot read mesh file {str(path)!r} (no such file)", source)
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except (OSError, ValueError, KeyError, IndexError, TypeError, struct.error, UnicodeDecodeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{field}: cannot read mesh file {str(path)!r} ({reason})", source) from None
    vertices = np.asarray(getattr(mesh, "vertices", ()), dtype=float).reshape(-1, 3)
    triangles = np.asarray(getattr(mesh, "faces", ()), dtype=np.int64).reshape(-1, 3)
    if len(vertices) == 0 or len(triangles) == 0:
        raise InputError(f"{field}: mesh file {str(path)!r} holds no triangles (the mesh is empty)", source)
    return vertices, triangles


def mesh_obstacle(index: int, entry: Mapping[str, Any], source: str) -> tuple[MeshObstacle, dict[str, Any]]:
    """The :class:`MeshObstacle` of ``obstacles[index]`` (a mapping with the one key ``mesh``).

    Returns the obstacle and its document entry with the triangles inline (a
    ``file:`` mesh embedded as ``vertices``/``triangles``, so that a plan that
    embeds the environment document stays self-contained).
    """
    field = f"obstacles[{index}].mesh"
    mesh = entry["mesh"]
    if not isinstance(mesh, Mapping):
        raise InputError(f"{field} must be a mapping, got {_short(mesh)}", source)
    keys = set(mesh)
    if keys == {"file"}:
        vertices, triangles = _read_file(mesh["file"], f"{field}.file", source)
        vertices = _vertices(vertices, f"{field}.file: vertices", source)
        triangles = _triangles(triangles, len(vertices), f"{field}.file: triangles", source)
        _reject_degenerate(vertices, triangles, f"{field}.file: triangles", source)
    elif keys == {"vertices", "triangles"}:
        vertices = _vertices(mesh["vertices"], f"{field}.vertices", source)
        triangles = _triangles(mesh["triangles"], len(vertices), f"{field}.triangles", source)
        _reject_degenerate(vertices, triangles, f"{field}.triangles", source)
    else:
        unknown = sorted(str(k) for k in keys - {"file", "vertices", "triangles"})
        detail = f"unknown field(s) {unknown}; " if unknown else ""
        raise InputError(f"{field}: {detail}give either 'file' or both 'vertices' and 'triangles'", source)
    inline = {"mesh": {"vertices": vertices.tolist(), "triangles": triangles.tolist()}} \
        if keys == {"file"} else dict(entry)
    return MeshObstacle(index, vertices, triangles), inline


__all__ = ["DEGENERATE_AREA", "mesh_obstacle"]
