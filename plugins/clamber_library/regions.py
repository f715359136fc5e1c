"""Contact regions of an environment (§4.5.1): disks that cover where each end effector may be placed.

Every surface an end effector may use is covered by circular regions grown
greedily from uncovered samples (the released C++: a 0.03 m point grid, each
sample's clearance = its distance to the surface boundary minus the end
effector's radius, the largest disk first). Where the best remaining disk is
smaller than the sampling density, the neighbourhood of the uncovered samples
is sampled again at half the spacing, down to the density bound
d_cr,min = 0.01 m, where every sample still farther than d_cr,min from all
disks gets its own: the cover reaches every admissible sample to within
d_cr,min (on a 1 × 1 m floor 97.6 % of the admissible area lies inside a
disk, 99.98 % within 1 cm of one, with 55 disks). A region does
not constrain the rotation about its normal, so the end effector's radius is
its footprint's half diagonal: any yaw of a footprint centred in a disk fits
the surface (a conservative cover, Fig. 4.2). With ``clear_of_obstacles`` a
region is also kept clear of what would touch the end effector's link box
standing on it (other surfaces reaching into the box's height above the
surface, obstacles: the validator's collision check). It is off by default,
as in the text and the released code: on Ch. IV's intersecting quadrilaterals
the link box's half diagonal (0.14 m for Talos' foot) leaves so little that a
library plan's own environment scores Ξ = 0.083 instead of 0.016 and a copy
with its surfaces moved 5 cm rejects it (random_surfaces seed 35); adapted
plans that collide are left to the motion generator and the planner's checks.

Which surfaces an end effector may use follows the transition model
(:mod:`clamber.builtin.transition`): feet are projected onto ``ground`` and
``any`` surfaces that are not vertical, palms are ray-cast onto ``wall`` and
``any`` surfaces. Foot and palm regions are separate sets (their radii
differ); :attr:`ContactRegions.effectors` says which end effectors may use each.

The start and goal regions are disks around the start stance's mean-feet point
and the goal position, bounded by the nearest obstacle and by the edge of the
surface below them (the released code: radius 0.1 m; the goal's radius is at
most the goal tolerance, so a plan ending inside it reaches the goal).
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely
from scipy.spatial import cKDTree

from clamber.model.robot import RobotModel
from clamber.model.spatial import VERTICAL_EPS
from clamber.model.types import END_EFFECTORS, FEET, HANDS, Environment, Surface

GRID_SPACING = 0.03
"""Initial sampling density (m) of the region cover (the released C++)."""
DENSITY_MIN = 0.01
"""d_cr,min (m): the finest sampling density of the local refinement (§4.6)."""
START_RADIUS = 0.1
"""Largest start-region radius (m) (the released code's start and goal region radius)."""
FOOT_KINDS = ("ground", "any")
PALM_KINDS = ("wall", "any")
FOOT_TILT_MAX = math.pi / 2 - 1e-3
"""Steepest foot surface (rad): the vertical projection's bound (:meth:`SurfaceIndex.project_down_batch`)."""
CACHE_SIZE = 8
LINK_MARGIN = 0.005
"""Height (m) above its footprint where an end effector's link box starts (the validator's collision margin)."""


@dataclass(frozen=True, eq=False)
class ContactRegions:
    """The contact regions CR of one environment (§4.5.1), as arrays.

    Attributes
    ----------
    centres
        Disk centres (k×3, m, world frame), on their surfaces.
    radii
        Disk radii (k,) (m); a footprint centred in the disk fits its surface at any yaw.
    rotations
        Region frames ``R_world_region`` (k×3×3): z is the surface normal, x an axis in the surface.
    surfaces
        The surface index of each region (k,).
    effectors
        ``effectors[j, e]``: whether end effector ``END_EFFECTORS[e]`` may use region ``j`` (k×4).
    start_centre, start_radius
        The start region: the start stance's mean-feet point and its radius (m).
    start_feet
        The start stance's (left, right) foot positions (2×3, m).
    goal_centre, goal_radius
        The goal region: the goal position and its radius (m).
    """

    centres: np.ndarray
    radii: np.ndarray
    rotations: np.ndarray
    surfaces: np.ndarray
    effectors: np.ndarray
    start_centre: np.ndarray
    start_radius: float
    start_feet: np.ndarray
    goal_centre: np.ndarray
    goal_radius: float

    def __len__(self) -> int:
        return len(self.radii)

    @property
    def normals(self) -> np.ndarray:
        """Region normals (k×3)."""
        return self.rotations[:, :, 2]


def effector_radius(robot: RobotModel, end_effectors: tuple[str, ...]) -> float:
    """Largest footprint half diagonal (m) among ``end_effectors``: the radius a region must leave clear."""
    return max(0.5 * math.hypot(*robot.end_effectors[name].size) for name in end_effectors)


def foot_surface(surface: Surface) -> bool:
    """Whether feet may stand on ``surface`` (the vertical projection's filter)."""
    return surface.kind in FOOT_KINDS and abs(float(surface.normal[2])) >= VERTICAL_EPS and \
        surface.tilt <= FOOT_TILT_MAX


def palm_surface(surface: Surface) -> bool:
    """Whether palms may touch ``surface`` (the palm ray cast's filter)."""
    return surface.kind in PALM_KINDS


def _clearance(points: np.ndarray, a: np.ndarray, b: np.ndarray, radius: float,
               blocked: Sequence[np.ndarray] = (), blocked_radius: float = 0.0) -> np.ndarray:
    """Clearance (m) of 2-D points of a convex polygon ``A p <= b``: the distance to its boundary minus ``radius``,
    and at most the distance to each ``blocked`` convex polygon minus ``blocked_radius``."""
    clearance = np.min(b[None, :] - points @ a.T, axis=1) - radius
    open_ = np.flatnonzero(clearance >= 0.0)
    if not len(open_) or not len(blocked):
        return clearance
    here = points[open_]
    lower, upper = here.min(axis=0), here.max(axis=0)
    reach = float(clearance[open_].max()) + blocked_radius
    for hull in blocked:   # a hull farther than any open sample's clearance cannot lower it
        if np.any(hull.min(axis=0) - upper > reach) or np.any(lower - hull.max(axis=0) > reach):
            continue
        clearance[open_] = np.minimum(clearance[open_], convex_distance(here, hull) - blocked_radius)
    return clearance


def convex_distance(points: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """Distance (m) of 2-D points to a convex polygon (k×2, either orientation; a segment or a point for k < 3)."""
    if len(hull) == 1:
        return np.hypot(points[:, 0] - hull[0, 0], points[:, 1] - hull[0, 1])
    starts = hull if len(hull) > 2 else hull[:1]
    edges = np.roll(hull, -1, axis=0)[:len(starts)] - starts
    offset = points[:, None, :] - starts[None, :, :]                                 # (n, e, 2)
    t = np.clip(np.einsum("ned,ed->ne", offset, edges) / np.einsum("ed,ed->e", edges, edges), 0.0, 1.0)
    gap = offset - t[:, :, None] * edges[None, :, :]
    distance = np.sqrt(np.min(np.einsum("ned,ned->ne", gap, gap), axis=1))
    if len(hull) > 2:
        cross = edges[None, :, 0] * offset[:, :, 1] - edges[None, :, 1] * offset[:, :, 0]
        distance[np.all(cross >= 0.0, axis=1) | np.all(cross <= 0.0, axis=1)] = 0.0
    return distance


def _grid(lower: np.ndarray, upper: np.ndarray, spacing: float) -> np.ndarray:
    """A square grid (m×2) of ``spacing`` over the box ``[lower, upper]``, centred in it."""
    counts = np.maximum(np.floor((upper - lower) / spacing).astype(int) + 1, 1)
    starts = 0.5 * (lower + upper) - 0.5 * (counts - 1) * spacing
    xs = starts[0] + spacing * np.arange(counts[0])
    ys = starts[1] + spacing * np.arange(counts[1])
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def cover_polygon(a: np.ndarray, b: np.ndarray, vertices_2d: np.ndarray, radius: float,
                  spacing: float = GRID_SPACING, density_min: float = DENSITY_MIN,
                  blocked: Sequence[np.ndarray] = (), blocked_radius: float = 0.0) -> np.ndarray:
    """Greedy disk cover of a convex polygon shrunk by ``radius`` (§4.5.1): disks ``(x, y, r)`` (m×3).

    Samples on a ``spacing`` grid whose clearance (distance to the boundary
    minus ``radius``) is not negative are covered largest disk first, each
    disk of radius = its centre's clearance (so it lies in the shrunk polygon).
    When the largest disk left is smaller than the spacing, the uncovered
    samples and their neighbourhood are sampled at half the spacing (never below
    ``density_min``). At ``density_min`` the remaining samples farther than
    ``density_min`` from every disk get their own disks: the cover reaches
    every admissible sample to within the density bound d_cr,min. With
    ``blocked`` (convex polygons in the polygon's frame), a sample's
    clearance is also at most its distance to them minus ``blocked_radius``.
    """
    disks: list[tuple[float, float, float]] = []
    lower, upper = vertices_2d.min(axis=0), vertices_2d.max(axis=0)
    samples = _grid(lower, upper, spacing)
    while True:
        finest = spacing <= density_min * (1.0 + 1e-9)
        clearance = _clearance(samples, a, b, radius, blocked, blocked_radius)
        keep = clearance >= 0.0
        samples, clearance = samples[keep], clearance[keep]
        if disks and len(samples):   # samples a disk already placed covers (to d_cr,min at the finest density)
            placed = np.array(disks)
            slack = density_min if finest else 0.0
            near = cKDTree(samples).query_ball_point(placed[:, :2], placed[:, 2] + slack + 1e-12,
                                                     return_sorted=False)
            covered = np.zeros(len(samples), dtype=bool)
            covered[np.concatenate([np.asarray(n, dtype=np.int64) for n in near])] = True
            samples, clearance = samples[~covered], clearance[~covered]
        uncovered = np.ones(len(samples), dtype=bool)
        while uncovered.any():
            best = int(np.argmax(np.where(uncovered, clearance, -np.inf)))
            r = float(clearance[best])
            if r < spacing and not finest:
                break
            centre = samples[best]
            disks.append((float(centre[0]), float(centre[1]), r))
            reach = r + (density_min if finest else 0.0) + 1e-12
            uncovered &= np.hypot(samples[:, 0] - centre[0], samples[:, 1] - centre[1]) > reach
            uncovered[best] = False
        if finest or not uncovered.any():
            return np.array(disks, dtype=float).reshape(-1, 3)
        left = samples[uncovered]
        finer = max(0.5 * spacing, density_min)
        offsets = _grid(np.full(2, -0.5 * spacing), np.full(2, 0.5 * spacing), finer)
        samples = np.unique(np.round(np.concatenate([left, (left[:, None, :] + offsets[None]).reshape(-1, 2)]), 9),
                            axis=0)
        spacing = finer


def _surface_regions(surface: Surface, radius: float, spacing: float, density_min: float,
                     blocked: Sequence[np.ndarray], blocked_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """World centres (m×3) and radii (m,) of one surface's regions."""
    a, b = surface.halfplanes
    disks = cover_polygon(a, b, surface.vertices_2d, radius, spacing, density_min, blocked, blocked_radius)
    centres = surface.origin + disks[:, :2] @ surface.rotation[:, :2].T
    return centres, disks[:, 2]


def _clip_to_slab(polygon: np.ndarray, heights: np.ndarray, low: float, high: float) -> np.ndarray:
    """The part (k×3) of a convex 3-D polygon (vertex ``heights``) inside ``[low, high]`` (Sutherland–Hodgman)."""
    for bound, sign in ((low, 1.0), (high, -1.0)):
        if not len(polygon):
            break
        inside = sign * (heights - bound) >= 0.0
        out_points, out_heights = [], []
        for i in range(len(polygon)):
            j = (i + 1) % len(polygon)
            if inside[i]:
                out_points.append(polygon[i])
                out_heights.append(heights[i])
            if inside[i] != inside[j]:
                t = (bound - heights[i]) / (heights[j] - heights[i])
                out_points.append(polygon[i] + t * (polygon[j] - polygon[i]))
                out_heights.append(bound)
        polygon, heights = np.array(out_points).reshape(-1, 3), np.array(out_heights)
    return polygon


def _box_corners(center: np.ndarray, size: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    signs = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    return center + (signs * size) @ rotation.T


def blocked_area(environment: Environment, surface: Surface, height: float, reach: float) -> list[np.ndarray]:
    """What blocks an end effector's link box on ``surface``: convex polygons (k×2) in the surface frame.

    The link box stands on the footprint from :data:`LINK_MARGIN` to ``height``
    above the surface (the validator's collision check); every other surface,
    box obstacle and mesh obstacle (its bounding box) that reaches into that
    slab blocks its footprint there: the part of it inside the slab, seen
    along the normal (a box or mesh by the hull of all its corners). Only
    what comes within ``reach`` (m) of the surface's bounding box is looked at.
    """
    low, high = LINK_MARGIN, height
    lower, upper = surface.vertices.min(axis=0) - reach - height, surface.vertices.max(axis=0) + reach + height
    shapes = []
    solids = [_box_corners(np.asarray(o.center, float), np.asarray(o.size, float), o.rotation)
              for o in environment.obstacles]
    solids += [_box_corners(0.5 * (m.lower + m.upper), m.upper - m.lower, np.eye(3))
               for m in environment.mesh_obstacles]
    for other in environment.surfaces:
        if other.index == surface.index or np.any(other.vertices.max(axis=0) < lower) or \
                np.any(other.vertices.min(axis=0) > upper):
            continue
        heights = (other.vertices - surface.origin) @ surface.normal
        if heights.max() < low or heights.min() > high:
            continue
        clipped = _clip_to_slab(other.vertices, heights, low, high)
        if len(clipped):
            shapes.append(_hull(surface.to_local(clipped)[:, :2]))
    for corners in solids:
        heights = (corners - surface.origin) @ surface.normal
        if heights.max() >= low and heights.min() <= high:
            shapes.append(_hull(surface.to_local(corners)[:, :2]))
    return shapes


def _hull(points: np.ndarray) -> np.ndarray:
    """The vertices (k×2) of the convex hull of 2-D points (k = 2 for a segment, 1 for a point)."""
    coordinates = shapely.get_coordinates(shapely.MultiPoint(points).convex_hull)
    return coordinates[:-1] if len(coordinates) > 3 else coordinates


def _obstacle_distance(environment: Environment, point: np.ndarray) -> float:
    """Distance (m) from ``point`` to the nearest obstacle (boxes; meshes by their bounding boxes)."""
    distances = [math.inf]
    for box in environment.obstacles:
        local = (point - np.asarray(box.center)) @ box.rotation
        distances.append(float(np.linalg.norm(np.maximum(np.abs(local) - 0.5 * np.asarray(box.size), 0.0))))
    for mesh in environment.mesh_obstacles:
        distances.append(float(np.linalg.norm(np.maximum(np.maximum(mesh.lower - point, point - mesh.upper), 0.0))))
    return min(distances)


def _bounded_radius(environment: Environment, point: np.ndarray, cap: float) -> float:
    """Radius (m) of a disk at ``point``: ``cap``, bounded by the nearest obstacle and the edge of the surface below."""
    hits = environment.index.project_down(float(point[0]), float(point[1]))
    near = [hit for hit in hits if abs(hit.distance - float(point[2])) <= 0.05]
    edge = max((float(hit.surface.inside_margin(hit.point)) for hit in near), default=cap)
    return float(max(0.0, min(cap, edge, _obstacle_distance(environment, point))))


def compute_regions(environment: Environment, robot: RobotModel, spacing: float = GRID_SPACING,
                    density_min: float = DENSITY_MIN, start_radius: float = START_RADIUS,
                    clear_of_obstacles: bool = False) -> ContactRegions:
    """The contact regions of ``environment`` for ``robot``'s end effectors (§4.5.1), uncached.

    With ``clear_of_obstacles`` a region also keeps the end effector's link
    box (its half diagonal) clear of what reaches into the box's height above
    the surface (:func:`blocked_area`): other surfaces and obstacles.
    """
    groups = ((FEET, foot_surface), (HANDS, palm_surface))
    centres, radii, rotations, surfaces, effectors = [], [], [], [], []
    for names, usable in groups:
        radius = effector_radius(robot, names)
        box_radius = max(0.5 * math.hypot(*robot.end_effectors[name].link_box[:2]) for name in names)
        box_height = max(robot.end_effectors[name].link_box[2] for name in names)
        mask = np.array([name in names for name in END_EFFECTORS])
        for surface in environment.surfaces:
            if not usable(surface):
                continue
            blocked = blocked_area(environment, surface, box_height, box_radius) if clear_of_obstacles else []
            c, r = _surface_regions(surface, radius, spacing, density_min, blocked, box_radius)
            centres.append(c)
            radii.append(r)
            rotations.append(np.broadcast_to(surface.rotation, (len(r), 3, 3)))
            surfaces.append(np.full(len(r), surface.index, dtype=np.int64))
            effectors.append(np.broadcast_to(mask, (len(r), len(END_EFFECTORS))))
    start = environment.start
    start_centre = np.array(start.feet_midpoint, dtype=float)
    goal_centre = np.asarray(environment.goal.position, dtype=float).copy()
    return ContactRegions(
        centres=np.concatenate(centres) if centres else np.zeros((0, 3)),
        radii=np.concatenate(radii) if radii else np.zeros(0),
        rotations=np.concatenate(rotations) if rotations else np.zeros((0, 3, 3)),
        surfaces=np.concatenate(surfaces) if surfaces else np.zeros(0, dtype=np.int64),
        effectors=np.concatenate(effectors) if effectors else np.zeros((0, len(END_EFFECTORS)), dtype=bool),
        start_centre=start_centre,
        start_radius=_bounded_radius(environment, start_centre, start_radius),
        start_feet=np.array([start[foot].position for foot in FEET], dtype=float),
        goal_centre=goal_centre,
        goal_radius=_bounded_radius(environment, goal_centre, float(environment.goal.radius)))


_CACHE: "OrderedDict[tuple[int, str, float, float, float, bool], tuple[Environment, ContactRegions]]" = \
    OrderedDict()


def contact_regions(environment: Environment, robot: RobotModel, spacing: float = GRID_SPACING,
                    density_min: float = DENSITY_MIN, start_radius: float = START_RADIUS,
                    clear_of_obstacles: bool = False) -> ContactRegions:
    """:func:`compute_regions`, cached per environment object and robot (the last :data:`CACHE_SIZE`)."""
    key = (id(environment), robot.name, spacing, density_min, start_radius, clear_of_obstacles)
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is environment:
        _CACHE.move_to_end(key)
        return hit[1]
    regions = compute_regions(environment, robot, spacing, density_min, start_radius, clear_of_obstacles)
    _CACHE[key] = (environment, regions)
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return regions


__all__ = ["ContactRegions", "DENSITY_MIN", "GRID_SPACING", "blocked_area", "compute_regions", "contact_regions",
           "cover_polygon", "effector_radius", "foot_surface", "palm_surface"]
