"""Environment files (SPEC §1): reading, validation, and building :class:`Environment`.

Every rejection raises :class:`~clamber.errors.InputError` naming the file, the
field (``surfaces[3]``, ``start.left_foot.quaternion``…) and the reason.
Nothing is silently repaired.
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from clamber.errors import InputError
from clamber.formats.mesh_obstacle import mesh_obstacle
from clamber.model.geometry import best_fit_plane, is_convex_ccw, newell_normal
from clamber.model.spatial import SurfaceIndex
from clamber.model.types import (
    FEET,
    HANDS,
    SURFACE_KINDS,
    Box,
    Contact,
    Disturbance,
    Environment,
    Goal,
    Stance,
    Surface,
)

ENVIRONMENT_FORMAT = "clamber.environment/1"
PLANARITY_TOLERANCE = 0.005
MIN_AREA = 1e-4
ON_SURFACE_TOLERANCE = 0.005
QUATERNION_TOLERANCE = 1e-3
START_NORMAL_TOLERANCE = math.radians(1.0)   # rad, start contact z axis vs surface normal (as validate.py)
MAGNITUDE_LIMIT = 1e6   # no number in an environment is larger (beyond it geometry overflows or hangs)
TOP_KEYS = {"format", "name", "friction", "surfaces", "start", "goal", "obstacles", "disturbances"}


def read_document(path: str | Path) -> tuple[dict[str, Any], str]:
    """Parse a ``*.yaml``/``*.json`` environment file; return the document and the sha256 of its bytes."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read environment file ({exc.strerror or exc})", str(path)) from None
    try:
        text = raw.decode("utf-8")
        document = json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
    except (UnicodeDecodeError, json.JSONDecodeError, yaml.YAMLError, RecursionError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, RecursionError):
            reason = "nested too deeply"
        raise InputError(f"not valid {'JSON' if path.suffix.lower() == '.json' else 'YAML'}: {reason}",
                         str(path)) from None
    if not isinstance(document, dict):
        raise InputError("the environment must be a mapping at the top level", str(path))
    return document, hashlib.sha256(raw).hexdigest()


def document_sha256(document: Mapping[str, Any]) -> str:
    """Hash of a document given as data (a generated scene): its canonical JSON."""
    try:
        canonical = json.dumps(document, sort_keys=True, separators=(",", ":"))
    except (TypeError, ValueError) as exc:
        raise InputError(f"the environment is not representable as JSON ({exc})") from None
    return hashlib.sha256(canonical.encode()).hexdigest()


def load_environment(path: str | Path) -> Environment:
    """Read and validate an environment file."""
    document, sha = read_document(path)
    return environment_from_document(document, source=str(path), sha256=sha)


def _short(value: Any, limit: int = 60) -> str:
    try:
        text = repr(value)
    except (ValueError, RecursionError):   # an int of more than sys.get_int_max_str_digits() digits
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _number(value: Any, field: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{field} must be a number, got {_short(value)}", source)
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"{field} is not finite ({_short(value)})", source)
    if abs(value) > MAGNITUDE_LIMIT:   # before float(): an int may be too large for a float
        raise InputError(f"{field} is out of range ({_short(value)}; the limit is {MAGNITUDE_LIMIT:g})", source)
    return float(value)


def _vector(value: Any, length: int, field: str, source: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise InputError(f"{field} must be a list of {length} numbers, got {_short(value)}", source)
    return np.array([_number(v, f"{field}[{i}]", source) for i, v in enumerate(value)])


def _mapping(value: Any, field: str, source: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise InputError(f"{field} must be a mapping, got {_short(value)}", source)
    return value


def _known(entry: Mapping[str, Any], allowed: set[str], field: str, source: str) -> None:
    unknown = set(entry) - allowed
    if unknown:
        raise InputError(f"{field}: unknown field(s) {_unknown(unknown)}", source)


def _list(value: Any, field: str, source: str) -> list[Any]:
    if value is None:
        return []
    if not isinstance(value, (list, tuple)):
        raise InputError(f"{field} must be a list, got {_short(value)}", source)
    return list(value)


def _unknown(keys: Any) -> list[str]:
    return sorted(repr(k) if not isinstance(k, str) else k for k in keys)


def _positive(value: Any, field: str, source: str) -> float:
    number = _number(value, field, source)
    if number <= 0.0:
        raise InputError(f"{field} must be positive, got {number:g}", source)
    return number


def _surface(index: int, entry: Any, friction: float, source: str) -> Surface:
    field = f"surfaces[{index}]"
    entry = _mapping(entry, field, source)
    unknown = set(entry) - {"vertices", "kind", "friction"}
    if unknown:
        raise InputError(f"{field}: unknown field(s) {_unknown(unknown)}", source)
    raw = entry.get("vertices")
    if not isinstance(raw, (list, tuple)):
        raise InputError(f"{field}.vertices must be a list of [x, y, z] points", source)
    vertices = np.array([_vector(v, 3, f"{field}.vertices[{i}]", source) for i, v in enumerate(raw)])
    distinct = np.unique(np.round(vertices, 9), axis=0) if len(vertices) else vertices
    if len(distinct) < 3 or len(distinct) != len(vertices):
        raise InputError(f"{field} is degenerate: needs at least 3 distinct vertices, none repeated", source)
    _, _, deviation = best_fit_plane(vertices)
    if deviation > PLANARITY_TOLERANCE:
        raise InputError(f"{field} is non-planar: a vertex is {deviation * 1000:.1f} mm off the best-fit "
                         f"plane (tolerance {PLANARITY_TOLERANCE * 1000:.0f} mm)", source)
    area = float(np.linalg.norm(newell_normal(vertices)))
    if area < MIN_AREA:
        raise InputError(f"{field} is degenerate: area {area:.2e} m^2 is about zero", source)
    kind = entry.get("kind", "any")
    if kind not in SURFACE_KINDS:
        raise InputError(f"{field}.kind must be one of {list(SURFACE_KINDS)}, got {_short(kind)}", source)
    mu = _positive(entry["friction"], f"{field}.friction", source) if "friction" in entry else friction
    surface = Surface.from_vertices(index, vertices, mu, kind)
    if not is_convex_ccw(surface.vertices_2d, tolerance=1e-9 * max(1.0, area)):
        raise InputError(f"{field} is non-convex (or has collinear vertices)", source)
    return surface


def _contact_on_surfaces(ee: str, entry: Any, surfaces: tuple[Surface, ...], source: str) -> Contact:
    field = f"start.{ee}"
    entry = _mapping(entry, field, source)
    _known(entry, {"position", "quaternion"}, field, source)
    position = _vector(entry.get("position"), 3, f"{field}.position", source)
    quaternion = _vector(entry.get("quaternion"), 4, f"{field}.quaternion", source)
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise InputError(f"{field}.quaternion is not unit length (norm {norm:.4f})", source)
    contact = Contact.from_quaternion(ee, position, quaternion, -1)
    touched = [s for s in surfaces
               if abs(float(s.signed_distance(position))) <= ON_SURFACE_TOLERANCE and s.inside_margin(position) >= 0]
    if not touched:
        raise InputError(f"{field} at {position.tolist()} lies on no surface", source)
    angles = [math.acos(float(np.clip(contact.normal @ s.normal, -1.0, 1.0))) for s in touched]
    best = int(np.argmin(angles))
    if angles[best] > START_NORMAL_TOLERANCE:
        raise InputError(f"{field}.quaternion: the contact z axis is {math.degrees(angles[best]):.1f} deg off "
                         f"the normal of surfaces[{touched[best].index}] (tolerance "
                         f"{math.degrees(START_NORMAL_TOLERANCE):g} deg); it must be the surface normal, "
                         f"pointing into free space (vertices counter-clockwise seen from the contact side)",
                         source)
    return Contact(ee, contact.position, contact.rotation, touched[best].index)


def environment_from_document(document: Mapping[str, Any], source: str = "<environment>",
                              sha256: str | None = None) -> Environment:
    """Validate a SPEC §1 document and build the :class:`Environment`."""
    document = _mapping(document, "environment", source)
    fmt = document.get("format")
    if fmt is None:
        raise InputError("missing field 'format' (expected 'clamber.environment/1')", source)
    if fmt != ENVIRONMENT_FORMAT:
        raise InputError(f"unknown format {_short(fmt)} (expected {ENVIRONMENT_FORMAT!r})", source)
    unknown = set(document) - TOP_KEYS
    if unknown:
        raise InputError(f"unknown field(s) {_unknown(unknown)}", source)
    name = document.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise InputError(f"name must be text, got {_short(name)}", source)
    friction = _positive(document.get("friction", 0.5), "friction", source)
    raw_surfaces = document.get("surfaces")
    if not isinstance(raw_surfaces, list) or not raw_surfaces:
        raise InputError("surfaces must be a non-empty list", source)
    surfaces = tuple(_surface(i, s, friction, source) for i, s in enumerate(raw_surfaces))

    start_doc = _mapping(document.get("start"), "start", source)
    unknown = set(start_doc) - set(FEET) - set(HANDS)
    if unknown:
        raise InputError(f"start: unknown end effector(s) {_unknown(unknown)}", source)
    for foot in FEET:
        if foot not in start_doc:
            raise InputError(f"start.{foot} is missing (a stance holds both feet)", source)
    start = Stance({ee: _contact_on_surfaces(ee, entry, surfaces, source) for ee, entry in start_doc.items()})

    goal_doc = _mapping(document.get("goal"), "goal", source)
    _known(goal_doc, {"position", "radius"}, "goal", source)
    goal = Goal(_vector(goal_doc.get("position"), 3, "goal.position", source),
                _positive(goal_doc.get("radius"), "goal.radius", source))
    index = SurfaceIndex(surfaces)
    below = index.project_down(goal.position[0], goal.position[1])
    if not any(abs(h.distance - goal.position[2]) <= goal.radius for h in below):
        raise InputError(f"goal.position {goal.position.tolist()} is on no walking surface "
                         f"(none within goal.radius below or above it)", source)

    obstacles, meshes, obstacle_entries = [], [], []
    for i, box in enumerate(_list(document.get("obstacles"), "obstacles", source)):
        field = f"obstacles[{i}]"
        box = _mapping(box, field, source)
        obstacle_entries.append(box)
        if "mesh" in box:   # a mesh obstacle (SPEC §1 extension, clamber.formats.mesh_obstacle)
            _known(box, {"mesh"}, field, source)
            mesh, obstacle_entries[-1] = mesh_obstacle(i, box, source)
            meshes.append(mesh)
            continue
        _known(box, {"center", "size", "quaternion"}, field, source)
        q = _vector(box.get("quaternion", [0, 0, 0, 1]), 4, f"{field}.quaternion", source)
        if abs(float(np.linalg.norm(q)) - 1.0) > QUATERNION_TOLERANCE:
            raise InputError(f"{field}.quaternion is not unit length", source)
        size = _vector(box.get("size"), 3, f"{field}.size", source)
        if np.any(size <= 0):
            raise InputError(f"{field}.size must be positive", source)
        obstacles.append(Box(_vector(box.get("center"), 3, f"{field}.center", source), size, q))

    disturbances = []
    for i, entry in enumerate(_list(document.get("disturbances"), "disturbances", source)):
        field = f"disturbances[{i}]"
        entry = _mapping(entry, field, source)
        _known(entry, {"region", "samples", "probability", "distribution"}, field, source)
        region = _mapping(entry.get("region"), f"{field}.region", source)
        _known(region, {"center", "size"}, f"{field}.region", source)
        samples = entry.get("samples")
        if not isinstance(samples, list) or not samples:
            raise InputError(f"{field}.samples must be a non-empty list of [x, y, z]", source)
        probability = _number(entry.get("probability"), f"{field}.probability", source)
        if not 0.0 <= probability <= 1.0:
            raise InputError(f"{field}.probability must be in [0, 1], got {probability:g}", source)
        size = _vector(region.get("size"), 3, f"{field}.region.size", source)
        if np.any(size <= 0):
            raise InputError(f"{field}.region.size must be positive", source)
        distribution = None
        if entry.get("distribution") is not None:
            spread = _mapping(entry["distribution"], f"{field}.distribution", source)
            _known(spread, {"center", "size"}, f"{field}.distribution", source)
            spread_size = _vector(spread.get("size"), 3, f"{field}.distribution.size", source)
            if np.any(spread_size < 0) or not np.any(spread_size > 0):
                raise InputError(f"{field}.distribution.size must be >= 0 with at least one positive side",
                                 source)
            distribution = (_vector(spread.get("center"), 3, f"{field}.distribution.center", source), spread_size)
        disturbances.append(Disturbance(
            _vector(region.get("center"), 3, f"{field}.region.center", source), size,
            np.array([_vector(s, 3, f"{field}.samples[{j}]", source) for j, s in enumerate(samples)]),
            probability, distribution))

    embedded = dict(document)
    if meshes:   # file meshes embedded inline: the document (and a plan embedding it) is self-contained
        embedded["obstacles"] = obstacle_entries
    return Environment(
        name=name, surfaces=surfaces, start=start, goal=goal, obstacles=tuple(obstacles),
        disturbances=tuple(disturbances), friction=friction, document=embedded,
        sha256=sha256 or document_sha256(document), source=source, index=index,
        mesh_obstacles=tuple(meshes))
