"""How well an extracted environment recovers a reference one (the issue 14 round-trip figures)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from clamber.model.types import Environment, Surface


@dataclass(frozen=True)
class Recovery:
    """Round-trip figures of an extracted environment against the reference.

    Attributes
    ----------
    area_fraction
        Share of the reference surfaces' area covered by matching extracted surfaces.
    worst_offset
        Largest plane-offset difference (m) of an extracted surface to its reference.
    worst_angle
        Largest normal difference (deg) of an extracted surface to its reference.
    largest_spurious
        Largest area (m^2) of an extracted surface lying on no reference surface.
    """

    area_fraction: float
    worst_offset: float
    worst_angle: float
    largest_spurious: float


def _in_frame(surface: Surface, points: np.ndarray) -> shapely.Polygon:
    local = (points - surface.origin) @ surface.rotation[:, :2]
    return shapely.Polygon(local)


def recovery(reference: Environment, extracted: Environment, angle: float = 5.0, offset: float = 0.05) -> Recovery:
    """Match each extracted surface to the reference surfaces within ``angle`` (deg) and ``offset`` (m)."""
    covered = [shapely.Polygon() for _ in reference.surfaces]
    worst_offset = worst_angle = largest_spurious = 0.0
    for piece in extracted.surfaces:
        own_area = float(shapely.Polygon(piece.vertices_2d).area)
        on_reference = 0.0
        for k, ref in enumerate(reference.surfaces):
            tilt = math.degrees(math.acos(float(np.clip(piece.normal @ ref.normal, -1.0, 1.0))))
            gap = float(np.max(np.abs((piece.vertices - ref.origin) @ ref.normal)))
            if tilt > angle or gap > offset:
                continue
            overlap = _in_frame(ref, piece.vertices).intersection(shapely.Polygon(ref.vertices_2d))
            if overlap.area <= 0.01 * own_area:   # a sliver of a neighbouring plane seen in projection
                continue
            on_reference += overlap.area
            covered[k] = covered[k].union(overlap)
            worst_offset, worst_angle = max(worst_offset, gap), max(worst_angle, tilt)
        largest_spurious = max(largest_spurious, own_area - on_reference)
    total = sum(shapely.Polygon(s.vertices_2d).area for s in reference.surfaces)
    return Recovery(sum(c.area for c in covered) / total, worst_offset, worst_angle, largest_spurious)
