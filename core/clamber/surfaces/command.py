"""``clamber surfaces INPUT out=env.yaml``: an environment from a mesh, a point cloud or a height map.

The pipeline: a :class:`~clamber.interfaces.surface_source.SurfaceSource`
(chosen by ``kind=`` or the file suffix, registered through the
``clamber_surface_sources`` hook) reads the file; planar regions are grown
(:mod:`clamber.surfaces.planes`), split into convex labelled polygons and
filtered (:mod:`clamber.surfaces.environment`); the start and goal are added
and the document is validated by the SPEC §1 loader before it is written
atomically — bad input leaves no ``out=`` file.
"""
from __future__ import annotations

import dataclasses
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import shapely
import shapely.ops
import yaml

from clamber.app.arguments import Option, parse_arguments
from clamber.errors import InputError
from clamber.interfaces.surface_source import SceneGeometry, SurfaceSource
from clamber.model.geometry import matrix_to_quaternion
from clamber.surfaces.convex import METHODS
from clamber.surfaces.environment import (ExtractedSurface, extract_surfaces, obstacle_mesh, reachable,
                                          region_of_point)
from clamber.surfaces.planes import mesh_regions, point_regions

USAGE = ("usage: clamber surfaces INPUT out=env.yaml [start=FILE] [goal=[x,y,z]] [goal_radius=R] "
         "[start_near=[x,y,z]] [kind=NAME] [resolution=M origin=[x,y,z] height_scale=S] [options]")
OPTIONS = {
    "out": Option(None, str), "start": Option(None, str), "goal": Option(None, list),
    "goal_radius": Option(0.3, float, gt=0), "start_near": Option(None, list), "kind": Option(None, str),
    "resolution": Option(None, float, gt=0), "origin": Option(None, list),
    "height_scale": Option(0.001, float, gt=0),
    "angle": Option(None, float, gt=0, lt=90), "offset": Option(None, float, gt=0),
    "cell": Option(0.02, float, gt=0), "min_area": Option(0.01, float, ge=0),
    "flatness": Option(0.005, float, gt=0), "inset": Option(None, float, ge=0), "obstacles": Option(None, bool),
    "ground_slope": Option(35.0, float, ge=0, le=90), "wall_tolerance": Option(15.0, float, ge=0, le=45),
    "reach": Option(1.0, float, gt=0), "friction": Option(0.5, float, gt=0),
    "method": Option("hertel_mehlhorn", str, choices=METHODS), "undersides": Option(False, bool), "name": Option(None, str),
}
FOOT_HALF_SPACING = 0.1   # m: the feet stand ±0.1 m either side of the start point
START_PAD = (0.34, 0.40)  # m: under a given start's feet (a foot up to 0.3 x 0.18 m, feet 0.2 m apart)


def surface_sources() -> dict[str, SurfaceSource]:
    """Every registered source by suffix or kind name (the ``clamber_surface_sources`` hook)."""
    from clamber.registry import build_registry

    sources: dict[str, SurfaceSource] = {}
    for found in build_registry().manager.hook.clamber_surface_sources():
        for key, source in (found or {}).items():
            sources[key] = source() if isinstance(source, type) else source
    return sources


def read_geometry(path: Path, options: Mapping[str, Any]) -> SceneGeometry:
    sources = surface_sources()
    key = options["kind"] or path.suffix.lower()
    if key not in sources:
        raise InputError(f"no surface source reads {key!r}; known: {sorted(sources)}", str(path))
    if not path.is_file():
        raise InputError("no such file", str(path))
    return sources[key].read(path, options)


def _point(value: Any, key: str) -> np.ndarray:
    if value is None or len(value) != 3 or not all(isinstance(v, (int, float)) for v in value):
        raise InputError(f"surfaces: {key} must be [x, y, z], got {value}")
    return np.asarray(value, dtype=float)


def start_block(path: str) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The ``start:`` block (and the ``goal:`` when there is one) of an environment or stance file."""
    from clamber.formats.environment import read_document

    document, _ = read_document(path)
    if not isinstance(document.get("start"), dict):
        raise InputError("holds no start: block", path)
    return document["start"], document.get("goal")


def start_pad(start: Mapping[str, Any]) -> np.ndarray | None:
    """World corners of the rectangle under a given start's two feet (:data:`START_PAD` m, feet frame).

    It is kept whole as one convex surface where a region holds it entirely, so
    that the convex split never runs a piece boundary under a start foot.
    """
    feet = [start.get(f) for f in ("left_foot", "right_foot")]
    if not all(isinstance(f, dict) and "position" in f and "quaternion" in f for f in feet):
        return None
    from scipy.spatial.transform import Rotation

    centre = 0.5 * (np.asarray(feet[0]["position"], dtype=float) + np.asarray(feet[1]["position"], dtype=float))
    rotation = Rotation.from_quat(feet[0]["quaternion"]).as_matrix()
    half = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * np.asarray(START_PAD) / 2
    return centre + half @ rotation[:, :2].T


def place_start(surfaces: list[ExtractedSurface], near: np.ndarray, goal: np.ndarray) -> dict[str, Any]:
    """Two feet ±0.1 m on the ground surface nearest ``near`` (largest first on ties), facing ``goal``."""
    ground = [s for s in surfaces if s.kind == "ground"]
    if not ground:
        raise InputError("surfaces: no ground surface was found to place the start on")

    def score(surface: ExtractedSurface) -> tuple[float, float]:
        return (round(float(np.min(np.linalg.norm(surface.vertices - near, axis=1))), 2), -surface.area)
    for surface in sorted(ground, key=score):
        normal = np.cross(surface.vertices[1] - surface.vertices[0], surface.vertices[2] - surface.vertices[0])
        normal /= np.linalg.norm(normal)
        forward = (goal - near) - ((goal - near) @ normal) * normal
        forward = forward / np.linalg.norm(forward) if np.linalg.norm(forward) > 1e-9 else np.cross(
            [0.0, 1.0, 0.0], normal)
        lateral = np.cross(normal, forward)
        rotation = np.column_stack([forward, lateral, normal])
        u, v = forward, lateral
        origin = surface.vertices[0]
        local = shapely.Polygon(np.column_stack([(surface.vertices - origin) @ u, (surface.vertices - origin) @ v]))
        room = local.buffer(-(FOOT_HALF_SPACING + 0.05))
        if room.is_empty:
            continue
        target = shapely.Point((near - origin) @ u, (near - origin) @ v)
        at = shapely.ops.nearest_points(room, target)[0]
        centre = origin + at.x * u + at.y * v
        quaternion = [float(q) for q in matrix_to_quaternion(rotation)]
        return {foot: {"position": [round(float(c), 6) for c in centre + side * FOOT_HALF_SPACING * lateral],
                       "quaternion": quaternion} for foot, side in (("left_foot", 1.0), ("right_foot", -1.0))}
    raise InputError("surfaces: no ground surface near start_near is wide enough for two feet")


def build_document(path: Path, options: Mapping[str, Any]) -> tuple[dict[str, Any], Counter]:
    """The SPEC §1 document extracted from ``path`` and the count of dropped regions by reason."""
    geometry = read_geometry(path, options)
    dropped: Counter = Counter()
    if geometry.triangles is not None:
        angle, offset = math.radians(options["angle"] or 0.25), options["offset"] or 0.005
        regions = mesh_regions(geometry, angle, offset, SLIVER)
    else:
        angle, offset = math.radians(options["angle"] or 10.0), options["offset"] or 0.02
        cell = options["resolution"] if geometry.grid is not None else options["cell"]
        inset = 0.0 if options["inset"] is None and geometry.grid is not None else options["inset"]
        regions = point_regions(geometry, angle, offset, cell, options["flatness"], inset, dropped)
        if geometry.grid is not None:   # a height map samples a riser as a strip of tilted edge cells
            steep = [r.contact and r.normal[2] < math.cos(math.radians(options["ground_slope"])) for r in regions]
            if any(steep):
                dropped["steeper than ground_slope in a height map (risers)"] += sum(steep)
            regions = [dataclasses.replace(r, contact=False) if s else r for r, s in zip(regions, steep)]
    goal_block = None
    if options["start"] is not None:
        start, goal_block = start_block(options["start"])
    pad = start_pad(start) if options["start"] is not None else None
    surfaces = extract_surfaces(regions, options["min_area"], options["ground_slope"],
                                options["wall_tolerance"], options["method"], dropped, options["undersides"], pad)
    if not surfaces:
        raise InputError(f"no planar region of at least min_area={options['min_area']:g} m^2 was found "
                         f"({sum(dropped.values())} dropped: {dict(dropped)})", str(path))
    if options["goal"] is not None:
        goal_block = {"position": _point(options["goal"], "goal").tolist(), "radius": options["goal_radius"]}
    if goal_block is None:
        raise InputError("surfaces: give goal=[x,y,z] (or a start= environment file holding a goal)")
    if options["start"] is None:
        near = _point(options["start_near"], "start_near") if options["start_near"] is not None else None
        if near is None:
            raise InputError("surfaces: give start=FILE or start_near=[x,y,z]")
        start = place_start(surfaces, near, np.asarray(goal_block["position"], dtype=float))
    seeds = {region_of_point(surfaces, np.asarray(c["position"], dtype=float)) for c in start.values()
             if isinstance(c, dict) and "position" in c}
    keep = reachable(surfaces, seeds, options["reach"])
    unreachable = {s.region for s in surfaces} - keep
    if unreachable:
        dropped[f"farther than reach={options['reach']:g} m from the start's regions"] += len(unreachable)
    surfaces = [s for s in surfaces if s.region in keep]
    obstacles = options["obstacles"] if options["obstacles"] is not None else geometry.triangles is None
    mesh = obstacle_mesh(regions, surfaces) if obstacles else None
    document = {
        "format": "clamber.environment/1", "name": options["name"] or path.stem, "friction": options["friction"],
        "surfaces": [{"vertices": [[round(float(c), 6) for c in v] for v in s.vertices], "kind": s.kind}
                     for s in surfaces],
        "start": start, "goal": goal_block,
    }
    if mesh is not None:
        document["obstacles"] = [mesh]
    return document, dropped


SLIVER = 1e-4   # m^2: mesh regions below it are not grown into outlines at all


def cmd_surfaces(argv: Sequence[str]) -> int:
    """``clamber surfaces INPUT out=env.yaml [start=FILE] [goal=[x,y,z]] [start_near=[x,y,z]]``: extract contact surfaces."""
    from clamber.formats.environment import environment_from_document
    from clamber.formats.plan import check_writable, write_atomic

    args = parse_arguments(argv, OPTIONS, "surfaces", positional=1, usage=USAGE)
    options = args.options
    if options["out"] is None:
        raise InputError(f"surfaces: out= is required; {USAGE}")
    out = check_writable(options["out"], "out")
    path = Path(args.positional[0])
    document, dropped = build_document(path, options)
    environment = environment_from_document(document, source=f"{path} (extracted)")
    write_atomic(out, lambda stream: yaml.safe_dump(document, stream, sort_keys=False))
    kinds = Counter(s.kind for s in environment.surfaces)
    detail = ", ".join(f"{n} {reason}" for reason, n in sorted(dropped.items())) or "none"
    print(f"clamber surfaces: {len(environment.surfaces)} surfaces ({dict(kinds)}), dropped: {detail}",
          file=sys.stderr)
    print(f"{out}: {len(environment.surfaces)} surfaces")
    return 0
