"""From planar regions to a ``clamber.environment/1`` document (SPEC §1).

Regions are split into convex pieces (:mod:`clamber.surfaces.convex`),
labelled by their normal (``ground`` within ``ground_slope`` of +z, ``wall``
within ``wall_tolerance`` of horizontal, else ``any``), and dropped when they
face down, are smaller than ``min_area`` or lie farther than ``reach`` from
every region connected to the start; each drop is counted by reason.
"""
from __future__ import annotations

import itertools
import math
from collections import Counter
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import cKDTree

from clamber.surfaces.convex import convex_pieces
from clamber.surfaces.planes import Region

MIN_TRIANGLE_AREA = 1e-8   # m^2: obstacle triangles below it (rounding to 1 µm) are left out
PAD_DISTANCE = 0.02       # m: a start pad this close to a region's plane is kept whole in it
SLIVER_AREA = 2e-4   # m^2: convex pieces below it are rounding slivers (the loader's MIN_AREA is 1e-4)


@dataclass(frozen=True)
class ExtractedSurface:
    """A convex contact polygon of region ``region``: CCW world vertices seen from the free side."""

    region: int
    vertices: np.ndarray
    kind: str
    area: float


def label(normal: np.ndarray, ground_slope: float, wall_tolerance: float) -> str | None:
    """``ground``, ``wall``, ``any``, or ``None`` for a region facing down (an underside)."""
    tilt = math.degrees(math.acos(float(np.clip(normal[2], -1.0, 1.0))))
    if tilt <= ground_slope:
        return "ground"
    if abs(tilt - 90.0) <= wall_tolerance:
        return "wall"
    return None if tilt > 90.0 + wall_tolerance else "any"


def extract_surfaces(regions: list[Region], min_area: float, ground_slope: float, wall_tolerance: float,
                     method: str, dropped: Counter, undersides: bool = False,
                     pad: np.ndarray | None = None) -> list[ExtractedSurface]:
    """Convex, labelled surfaces of ``regions``; what is left out is counted in ``dropped``.

    With ``undersides`` a region facing down is kept as ``any`` (a palm may push on a ceiling).
    ``pad`` (world corners of a convex polygon, the given start's feet) is kept
    as one piece of the region whose outline holds it within 2 cm of its plane.
    """
    surfaces = []
    for index, region in enumerate(regions):
        if not region.contact:   # counted where it was set apart
            continue
        kind = label(region.normal, ground_slope, wall_tolerance)
        if kind is None and undersides:
            kind = "any"
        if kind is None:
            dropped["faces down"] += 1
            continue
        if region.outline.area < min_area:
            dropped[f"smaller than min_area={min_area:g} m^2"] += 1
            continue
        for ring in pieces_around(region, pad, method):
            area = float(shapely.Polygon(ring).area)
            if area < SLIVER_AREA:
                dropped["convex sliver"] += 1
                continue
            surfaces.append(ExtractedSurface(index, region.lift(ring), kind, area))
    return surfaces


def pieces_around(region: Region, pad: np.ndarray | None, method: str) -> list[np.ndarray]:
    """The convex pieces of ``region``'s outline; ``pad`` is made one of them when the outline holds it
    but no piece does (a mesh's convex region is left whole)."""
    pieces = convex_pieces(region.outline, method)
    if pad is not None and float(np.max(np.abs(pad @ region.normal - region.offset))) <= PAD_DISTANCE:
        local = shapely.Polygon(np.column_stack([(pad - region.origin) @ region.u, (pad - region.origin) @ region.v]))
        if region.outline.contains(local) and not any(shapely.Polygon(r).buffer(1e-9).contains(local)
                                                      for r in pieces):
            ring = np.asarray(shapely.orient_polygons(local).exterior.coords)[:-1]
            return [ring, *convex_pieces(region.outline.difference(local), method)]
    return pieces


def boundary_samples(vertices: np.ndarray, spacing: float = 0.05) -> np.ndarray:
    """Points along a closed polygon's edges, at most ``spacing`` apart."""
    samples = []
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0)):
        count = max(1, int(math.ceil(np.linalg.norm(b - a) / spacing)))
        samples.append(a + np.outer(np.arange(count) / count, b - a))
    return np.concatenate(samples)


def reachable(surfaces: list[ExtractedSurface], seeds: set[int], reach: float) -> set[int]:
    """Regions joined to ``seeds`` by a chain of regions whose boundaries come within ``reach``."""
    samples = [boundary_samples(s.vertices) for s in surfaces]
    owner = np.concatenate([np.full(len(p), s.region) for p, s in zip(samples, surfaces)])
    tree = cKDTree(np.concatenate(samples))
    by_region: dict[int, list[np.ndarray]] = {}
    for points, surface in zip(samples, surfaces):
        by_region.setdefault(surface.region, []).append(points)
    found, frontier = set(seeds), list(seeds)
    while frontier:
        region = frontier.pop()
        near = tree.query_ball_point(np.concatenate(by_region[region]), reach, return_sorted=False)
        hits = np.fromiter(itertools.chain.from_iterable(near), dtype=np.int64)
        for other in set(np.unique(owner[hits]).tolist()) - found:
            found.add(other)
            frontier.append(other)
    return found


def region_of_point(surfaces: list[ExtractedSurface], point: np.ndarray) -> int:
    """The region of the surface nearest ``point`` (plane distance and outside distance)."""
    def distance(surface: ExtractedSurface) -> float:
        normal = np.cross(surface.vertices[1] - surface.vertices[0], surface.vertices[2] - surface.vertices[0])
        normal /= np.linalg.norm(normal)
        plane = float(abs((point - surface.vertices[0]) @ normal))
        u = surface.vertices[1] - surface.vertices[0]
        u /= np.linalg.norm(u)
        v = np.cross(normal, u)
        local = np.column_stack([(surface.vertices - surface.vertices[0]) @ u,
                                 (surface.vertices - surface.vertices[0]) @ v])
        at = shapely.Point((point - surface.vertices[0]) @ u, (point - surface.vertices[0]) @ v)
        return math.hypot(plane, shapely.Polygon(local).distance(at))
    return min(surfaces, key=distance).region


def obstacle_mesh(regions: list[Region], surfaces: list[ExtractedSurface]) -> dict | None:
    """One mesh obstacle (docs/formats.md) of the sensed geometry that is no contact surface, or ``None``.

    Per region: its ``extent`` (or outline) less the convex pieces kept from it —
    the band a cloud's outline was inset by, and whole regions dropped (too
    small, facing down, out of reach, split-off creases). A plan may not stand
    there, and its link boxes may not pass through it either.
    """
    kept: dict[int, list[np.ndarray]] = {}
    for surface in surfaces:
        kept.setdefault(surface.region, []).append(surface.vertices)
    corners = []
    for index, region in enumerate(regions):
        extent = region.extent if region.extent is not None else region.outline
        pieces = [shapely.Polygon(np.column_stack([(v - region.origin) @ region.u, (v - region.origin) @ region.v]))
                  for v in kept.get(index, [])]
        rest = extent.difference(shapely.union_all(pieces)) if pieces else extent
        if rest.area < SLIVER_AREA:
            continue
        corners.extend(region.lift(ring) for ring in convex_pieces(rest, "triangles") if len(ring) == 3)
    if not corners:
        return None
    triangles = np.round(np.stack(corners), 6)   # as the document is written
    doubled = np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1)
    triangles = triangles[doubled > 2 * MIN_TRIANGLE_AREA]
    if not len(triangles):
        return None
    vertices, inverse = np.unique(triangles.reshape(-1, 3), axis=0, return_inverse=True)
    return {"mesh": {"vertices": vertices.tolist(), "triangles": inverse.reshape(-1, 3).tolist()}}
