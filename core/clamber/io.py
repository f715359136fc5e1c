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
from clamber.geometry import best_fit_plane, is_convex_ccw, newell_normal
from clamber.spatial import SurfaceIndex
from clamber.types import (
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
    except (UnicodeDecodeError, json.JSONDecodeError, yaml.YAMLError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"not valid {'JSON' if path.suffix.lower() == '.json' else 'YAML'}: {reason}",
                         str(path)) from None
    if not isinstance(document, dict):
        raise InputError("the environment must be a mapping at the top level", str(path))
    return document, hashlib.sha256(raw).hexdigest()


def document_sha256(document: Mapping[str, Any]) -> str:
    """Hash of a document given as data (a generated scene): its canonical JSON."""
    canonical = json.dumps(document, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


def load_environment(path: str | Path) -> Environment:
    """Read and validate an environment file."""
    document, sha = read_document(path)
    return environment_from_document(document, source=str(path), sha256=sha)


def _number(value: Any, field: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{field} must be a number, got {value!r}", source)
    if not math.isfinite(value):
        raise InputError(f"{field} is not finite ({value!r})", source)
    return float(value)


def _vector(value: Any, length: int, field: str, source: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise InputError(f"{field} must be a list of {length} numbers, got {value!r}", source)
    return np.array([_number(v, f"{field}[{i}]", source) for i, v in enumerate(value)])


def _mapping(value: Any, field: str, source: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise InputError(f"{field} must be a mapping, got {value!r}", source)
    return value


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
        raise InputError(f"{field}: unknown field(s) {sorted(unknown)}", source)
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
        raise InputError(f"{field}.kind must be one of {list(SURFACE_KINDS)}, got {kind!r}", source)
    mu = _positive(entry["friction"], f"{field}.friction", source) if "friction" in entry else friction
    surface = Surface.from_vertices(index, vertices, mu, kind)
    if not is_convex_ccw(surface.vertices_2d, tolerance=1e-9 * max(1.0, area)):
        raise InputError(f"{field} is non-convex (or has collinear vertices)", source)
    return surface


def _contact_on_surfaces(ee: str, entry: Any, surfaces: tuple[Surface, ...], source: str) -> Contact:
    field = f"start.{ee}"
    entry = _mapping(entry, field, source)
    position = _vector(entry.get("position"), 3, f"{field}.position", source)
    quaternion = _vector(entry.get("quaternion"), 4, f"{field}.quaternion", source)
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise InputError(f"{field}.quaternion is not unit length (norm {norm:.4f})", source)
    best: Surface | None = None
    for s in surfaces:
        if abs(float(s.signed_distance(position))) <= ON_SURFACE_TOLERANCE and s.inside_margin(position) >= 0:
            best = s
            break
    if best is None:
        raise InputError(f"{field} at {position.tolist()} lies on no surface", source)
    return Contact.from_quaternion(ee, position, quaternion, best.index)


def environment_from_document(document: Mapping[str, Any], source: str = "<environment>",
                              sha256: str | None = None) -> Environment:
    """Validate a SPEC §1 document and build the :class:`Environment`."""
    document = _mapping(document, "environment", source)
    fmt = document.get("format")
    if fmt is None:
        raise InputError("missing field 'format' (expected 'clamber.environment/1')", source)
    if fmt != ENVIRONMENT_FORMAT:
        raise InputError(f"unknown format {fmt!r} (expected {ENVIRONMENT_FORMAT!r})", source)
    unknown = set(document) - TOP_KEYS
    if unknown:
        raise InputError(f"unknown field(s) {sorted(unknown)}", source)
    name = document.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise InputError(f"name must be text, got {name!r}", source)
    friction = _positive(document.get("friction", 0.5), "friction", source)
    raw_surfaces = document.get("surfaces")
    if not isinstance(raw_surfaces, list) or not raw_surfaces:
        raise InputError("surfaces must be a non-empty list", source)
    surfaces = tuple(_surface(i, s, friction, source) for i, s in enumerate(raw_surfaces))

    start_doc = _mapping(document.get("start"), "start", source)
    unknown = set(start_doc) - set(FEET) - set(HANDS)
    if unknown:
        raise InputError(f"start: unknown end effector(s) {sorted(unknown)}", source)
    for foot in FEET:
        if foot not in start_doc:
            raise InputError(f"start.{foot} is missing (a stance holds both feet)", source)
    start = Stance({ee: _contact_on_surfaces(ee, entry, surfaces, source) for ee, entry in start_doc.items()})

    goal_doc = _mapping(document.get("goal"), "goal", source)
    goal = Goal(_vector(goal_doc.get("position"), 3, "goal.position", source),
                _positive(goal_doc.get("radius"), "goal.radius", source))
    index = SurfaceIndex(surfaces)
    below = index.project_down(goal.position[0], goal.position[1])
    if not any(abs(h.distance - goal.position[2]) <= goal.radius for h in below):
        raise InputError(f"goal.position {goal.position.tolist()} is on no walking surface "
                         f"(none within goal.radius below or above it)", source)

    obstacles = []
    for i, box in enumerate(document.get("obstacles") or []):
        field = f"obstacles[{i}]"
        box = _mapping(box, field, source)
        q = _vector(box.get("quaternion", [0, 0, 0, 1]), 4, f"{field}.quaternion", source)
        if abs(float(np.linalg.norm(q)) - 1.0) > QUATERNION_TOLERANCE:
            raise InputError(f"{field}.quaternion is not unit length", source)
        size = _vector(box.get("size"), 3, f"{field}.size", source)
        if np.any(size <= 0):
            raise InputError(f"{field}.size must be positive", source)
        obstacles.append(Box(_vector(box.get("center"), 3, f"{field}.center", source), size, q))

    disturbances = []
    for i, entry in enumerate(document.get("disturbances") or []):
        field = f"disturbances[{i}]"
        entry = _mapping(entry, field, source)
        region = _mapping(entry.get("region"), f"{field}.region", source)
        samples = entry.get("samples")
        if not isinstance(samples, list) or not samples:
            raise InputError(f"{field}.samples must be a non-empty list of [x, y, z]", source)
        probability = _number(entry.get("probability"), f"{field}.probability", source)
        if not 0.0 <= probability <= 1.0:
            raise InputError(f"{field}.probability must be in [0, 1], got {probability:g}", source)
        size = _vector(region.get("size"), 3, f"{field}.region.size", source)
        if np.any(size <= 0):
            raise InputError(f"{field}.region.size must be positive", source)
        disturbances.append(Disturbance(
            _vector(region.get("center"), 3, f"{field}.region.center", source), size,
            np.array([_vector(s, 3, f"{field}.samples[{j}]", source) for j, s in enumerate(samples)]),
            probability))

    return Environment(
        name=name, surfaces=surfaces, start=start, goal=goal, obstacles=tuple(obstacles),
        disturbances=tuple(disturbances), friction=friction, document=dict(document),
        sha256=sha256 or document_sha256(document), source=source, index=index)
