"""Convex decomposition of a region's outline (the format holds convex polygons only, SPEC §1).

``hertel_mehlhorn`` (the default): a constrained Delaunay triangulation
(``shapely.constrained_delaunay_triangles``, holes respected) whose adjacent
pieces are merged greedily while their union stays convex — Hertel and
Mehlhorn's bound: at most four times the minimum number of convex pieces.
``triangles``: the constrained triangulation alone, for comparison
(docs/surfaces.md gives both on the same inputs).
"""
from __future__ import annotations

import numpy as np
import shapely

METHODS = ("hertel_mehlhorn", "triangles")
CONVEX_SLACK = 1e-9   # m^2 of hull area over piece area still counted convex (rounding)


def polygons_of(geometry: shapely.Geometry) -> list[shapely.Polygon]:
    """The polygons of a (multi)polygon or collection, empty ones left out."""
    parts = shapely.get_parts(geometry)
    return [p for p in parts if isinstance(p, shapely.Polygon) and not p.is_empty and p.area > 0]


def is_convex(piece: shapely.Geometry) -> bool:
    return isinstance(piece, shapely.Polygon) and piece.convex_hull.area - piece.area <= CONVEX_SLACK * max(
        1.0, piece.area)


def _edges(piece: shapely.Polygon) -> set[tuple[tuple[float, float], tuple[float, float]]]:
    ring = np.round(np.asarray(piece.exterior.coords), 9)
    return {tuple(sorted((tuple(a), tuple(b)))) for a, b in zip(ring[:-1], ring[1:])}   # type: ignore[misc]


def hertel_mehlhorn(triangles: list[shapely.Polygon]) -> list[shapely.Polygon]:
    """Greedily merge pieces sharing an edge while the union stays convex (largest pieces first)."""
    pieces = sorted(triangles, key=lambda p: -p.area)
    edges = [_edges(p) for p in pieces]
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                if not edges[i] & edges[j]:
                    continue
                union = shapely.union(pieces[i], pieces[j], grid_size=1e-9)
                if not is_convex(union):
                    continue
                union = shapely.simplify(union.convex_hull, 1e-9)
                pieces[i], edges[i] = union, _edges(union)
                del pieces[j], edges[j]
                merged = True
                break
            if merged:
                break
    return pieces


def convex_pieces(outline: shapely.Geometry, method: str = "hertel_mehlhorn") -> list[np.ndarray]:
    """Counter-clockwise vertex rings (k×2, not closed) of convex pieces covering ``outline``."""
    rings = []
    for polygon in polygons_of(shapely.make_valid(outline)):
        polygon = shapely.make_valid(shapely.simplify(polygon, 1e-7))
        if not isinstance(polygon, shapely.Polygon):
            rings.extend(convex_pieces(polygon, method))
            continue
        if is_convex(polygon):
            pieces = [polygon]
        else:
            triangles = polygons_of(shapely.constrained_delaunay_triangles(polygon))
            pieces = hertel_mehlhorn(triangles) if method == "hertel_mehlhorn" else triangles
        for piece in pieces:
            ring = strictly_convex(np.asarray(shapely.orient_polygons(piece).exterior.coords)[:-1])
            if len(ring) >= 3:
                rings.append(ring)
    return rings


def strictly_convex(ring: np.ndarray, tolerance: float = 1e-7) -> np.ndarray:
    """``ring`` without its (nearly) collinear vertices: the loader rejects those (SPEC §1)."""
    changed = True
    while changed and len(ring) > 3:
        before, after = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
        a, b = ring - before, after - ring
        turn = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        flat = turn <= tolerance
        changed = bool(flat.any())
        if changed:
            ring = np.delete(ring, int(np.argmin(turn)), axis=0)
    return ring
