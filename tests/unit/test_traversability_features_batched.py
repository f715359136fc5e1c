"""The Ch. V features (Alg. 5) computed in chunks of windows, their palm rays sharing their origins' plane and box
tests, equal the former one-batch, one-ray-at-a-time computation, and a
deadline stops them between chunks (the segmented planner then ends with the start stance only)."""
from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest

from clamber.app.cli import compose
from clamber.app.compose import build_planner, finish_plan, robot_of
from clamber.interfaces import SearchLimits
from clamber.model.spatial import SurfaceIndex
from clamber.scenes import load_scene
from clamber_traversability.contact_points import PALM_KINDS, _covered, clearance_score
from clamber_traversability.features import FeaturesStopped, TraversabilityFeatures
from clamber_traversability.guiding_path import TorsoGrid

#: builtin scenes with walls, and the stride through their windows (6: a cell's headings k and k + 6, twins)
SCENES = (("walk_flat_with_wall", 0, 1), ("two_corridor", 0, 6), ("two_staircase", 1, 6))


def former_cast_rays(index: SurfaceIndex, candidates: np.ndarray, origins: np.ndarray, directions: np.ndarray,
              length: float, bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The former ray cast: every (ray, candidate plane) pair tested in float32, the pairs kept redone exactly."""
    normals = index.normals[candidates]
    offsets = np.einsum("ij,ij->i", index.origins[candidates], normals)
    # every (ray, plane) pair in float32 without a division: t = reach / facing ∈ [0, length] with facing < 0
    # is reach ≤ 0 and reach ≥ length · facing (a margin of 1e-4 m each side); the pairs kept are redone exactly
    normals32 = normals.astype(np.float32)
    facing = directions.astype(np.float32) @ normals32.T                                     # (r, k)
    reach = offsets.astype(np.float32)[None, :] - origins.astype(np.float32) @ normals32.T
    ray, which = np.divmod(np.flatnonzero((facing < -1e-7) & (reach <= 1e-4) & (reach >= (length + 1e-4) * facing)),
                           len(candidates))   # (flat indices: several times faster than a 2-D nonzero)
    facing64 = np.einsum("ij,ij->i", directions[ray], normals[which])
    distance = (offsets[which] - np.einsum("ij,ij->i", origins[ray], normals[which])) / facing64
    exact = (facing64 < -1e-9) & (distance >= 0.0) & (distance <= length)
    ray, which, distance = ray[exact], which[exact], distance[exact]
    points = origins[ray] + distance[:, None] * directions[ray]
    # the polygon's bounding box first (cheap), its half-planes only for the points inside it
    box = bounds[which]
    near = np.all((points >= box[:, :3] - 1e-6) & (points <= box[:, 3:] + 1e-6), axis=1)
    ray, which, distance, points = ray[near], which[near], distance[near], points[near]
    surface = candidates[which]
    local = np.einsum("ni,nij->nj", points - index.origins[surface], index.rotations_xy[surface])
    inside = np.all(np.einsum("nj,njw->nw", local, index.local_at[surface]) <= index.local_b[surface], axis=1)
    ray, distance, points, surface = ray[inside], distance[inside], points[inside], surface[inside]
    order = np.lexsort((surface, distance, ray))
    ray, distance, points, surface = ray[order], distance[order], points[order], surface[order]
    first = np.r_[True, ray[1:] != ray[:-1]] if len(ray) else np.zeros(0, dtype=bool)
    found = np.full(len(origins), -1)
    hits = np.full((len(origins), 3), np.nan)
    distances = np.full(len(origins), np.inf)
    found[ray[first]] = surface[first]
    hits[ray[first]] = points[first]
    distances[ray[first]] = distance[first]
    return found, hits, distances


def former_hand_scores(computer: TraversabilityFeatures, windows: np.ndarray, height: np.ndarray, hand: int,
                       tile: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """The former palm scores of one hand: each ray on its own against the palm surfaces near its 0.3 m tile."""
    settings = computer.settings
    n = len(windows)
    scores = np.zeros((n, 2))
    reach = np.zeros(n, dtype=bool)
    pitch = np.radians(np.asarray(settings.palm_pitch_deg, dtype=float))
    yaw = np.radians(np.asarray(settings.palm_yaw_deg, dtype=float))
    pitch, yaw = (a.ravel() for a in np.meshgrid(pitch, yaw, indexing="ij"))
    rays = len(pitch)
    ground = np.flatnonzero(np.isfinite(height))
    if not len(ground):
        return scores, reach
    tiles = np.floor(windows[ground, :2] / tile).astype(np.intp)
    order = np.lexsort((tiles[:, 1], tiles[:, 0]))
    ground, tiles = ground[order], tiles[order]
    breaks = np.flatnonzero(np.any(np.diff(tiles, axis=0) != 0, axis=1)) + 1
    r_ins, r_cir = settings.palm_clearance
    low, high = settings.palm_length
    sx, sy, sz = settings.shoulders[hand]
    side = 1.0 if hand == 0 else -1.0
    surfaces = computer.environment.surfaces
    palms = np.array([p.kind in PALM_KINDS for p in surfaces], dtype=bool)
    bounds = np.array([np.r_[p.vertices.min(axis=0), p.vertices.max(axis=0)] for p in surfaces]).reshape(-1, 6)
    span = high + math.hypot(sx, sy)
    for rows in np.split(ground, breaks):
        x, y, theta = windows[rows, 0], windows[rows, 1], windows[rows, 2]
        z_low, z_high = np.min(height[rows]) + sz - high, np.max(height[rows]) + sz + high
        candidates = np.flatnonzero(palms & (bounds[:, 0] <= x.max() + span) & (bounds[:, 3] >= x.min() - span)
                                    & (bounds[:, 1] <= y.max() + span) & (bounds[:, 4] >= y.min() - span)
                                    & (bounds[:, 2] <= z_high) & (bounds[:, 5] >= z_low))
        if not len(candidates):
            continue
        c, s = np.cos(theta), np.sin(theta)
        origin = np.column_stack([x + c * sx - s * sy, y + s * sx + c * sy, height[rows] + sz])
        azimuth = theta[:, None] + side * (math.pi / 2 - pitch[None, :])          # (r, rays)
        direction = np.stack([np.cos(azimuth) * np.cos(yaw), np.sin(azimuth) * np.cos(yaw),
                              np.broadcast_to(np.sin(yaw), azimuth.shape)], axis=-1)
        found, points, distance = former_cast_rays(computer.environment.index, candidates,
                                                   np.repeat(origin, rays, axis=0),
                                                   direction.reshape(-1, 3), high, bounds[candidates])
        hit = np.flatnonzero((found >= 0) & (distance >= low))
        if not len(hit):
            continue
        window = hit // rays
        value = clearance_score(computer.grids.lookup(computer.environment, found[hit], points[hit]), r_ins, r_cir)
        ahead = c[window] * (points[hit, 0] - x[window]) + s[window] * (points[hit, 1] - y[window])
        share = np.where(np.abs(ahead) <= 1e-9, 0.5, (ahead > 0.0).astype(float))
        np.add.at(scores, (rows[window], 0), value * share)
        np.add.at(scores, (rows[window], 1), value * (1.0 - share))
        reach[rows[window]] = True
    return scores, reach


def former_palm_scores(computer: TraversabilityFeatures, windows: np.ndarray,
                       height: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The former S_p and reach: the right hand as the left hand of the window turned by π."""
    n = len(windows)
    both = np.concatenate([windows, windows + np.array([0.0, 0.0, math.pi])])
    key = np.column_stack([both[:, :2], np.mod(both[:, 2], 2 * math.pi)])
    _, first, inverse = np.unique(np.round(key, 6), axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    scores, reached = former_hand_scores(computer, both[first], np.concatenate([height, height])[first], 0)
    left, right = inverse[:n], inverse[n:]
    palm = np.column_stack([scores[left, 0], scores[left, 1], scores[right, 0], scores[right, 1]])
    return palm, np.column_stack([reached[left], reached[right]])


@pytest.mark.parametrize("name,seed,stride", SCENES)
def test_chunked_features_with_shared_ray_origins_equal_the_former_computation(name: str, seed: int,
                                                                               stride: int) -> None:
    environment = load_scene(name, seed)
    computer = TraversabilityFeatures(environment)
    windows = TorsoGrid.of(environment, 0.15, math.radians(30.0)).windows()[::stride]
    features = computer.compute(windows, chunk=700)   # no multiple of the headings kept: cuts move to a cell's first
    # the former computation: Alg. 5 on the whole batch at once, every palm ray cast on its own
    foot, combinations, height = computer.foot_scores(windows)
    palm, reach = former_palm_scores(computer, windows, height)
    assert reach[:, 0].sum() > 100 and reach[:, 1].sum() > 100 and palm.max() > 1.0   # walls within reach
    assert combinations.max() == 111 and np.isnan(height).any()                     # open floor and holes
    for got, expected in zip((features.foot, features.combinations, features.palm, features.reach),
                             (foot, combinations, palm, reach)):
        assert np.array_equal(got, expected)


def test_a_passed_deadline_stops_the_features_between_chunks() -> None:
    environment = load_scene("two_corridor", 0)
    computer = TraversabilityFeatures(environment)
    windows = TorsoGrid.of(environment, 0.15, math.radians(30.0)).windows()
    with pytest.raises(FeaturesStopped, match="windows"):
        computer.compute(windows, deadline=time.monotonic())


def test_a_deadline_inside_the_features_stops_the_segmented_planner_with_the_start_only() -> None:
    cfg, registry = compose(["env=two_corridor", "seed=0", "planner=segmented", "traversability=features",
                             "planner.ra_planner=null", "plot=null", "progress=false", "time_limit=0.2"])
    environment, robot = load_scene("two_corridor", 0), robot_of(cfg)
    planner = build_planner(cfg, registry, environment, robot)
    # the clock started 0.2 s ago: the deadline has passed when the features begin, on any machine
    outcome = planner.plan(SearchLimits(time_limit=0.2, started=time.monotonic() - 0.2))
    document, report = finish_plan(outcome, cfg, registry, environment, robot)
    assert report.ok, report.summary()
    assert document["status"] == "no_plan"      # timeout only for an interrupted run (docs: segmented planner)
    done, total = (int(v) for v in re.search(r"after (\d+) of (\d+) windows of the guiding path's features", document["message"]).groups())
    assert done < total == len(TorsoGrid.of(environment, 0.15, math.radians(30.0)).windows())
    assert len(document["stances"]) == 1 and document["transitions"] == [] and "guiding_path" not in document
    assert document["stats"]["guiding_path"] == "stopped" and document["stats"]["segment_count"] == 0


@pytest.mark.parametrize("name,seed", [("two_corridor", 0), ("two_staircase", 1)])
def test_the_covering_test_pruned_by_bounding_boxes_equals_the_unpruned_one(name: str, seed: int) -> None:
    environment = load_scene(name, seed)
    unbounded = np.tile(np.r_[np.full(3, -np.inf), np.full(3, np.inf)], (len(environment.surfaces), 1))
    bounds = np.array([np.r_[s.vertices.min(axis=0), s.vertices.max(axis=0)] for s in environment.surfaces])
    covered = 0
    for surface in environment.surfaces:
        lo, hi = surface.vertices_2d.min(axis=0), surface.vertices_2d.max(axis=0)
        i, j = np.meshgrid(np.linspace(lo[0], hi[0], 12), np.linspace(lo[1], hi[1], 12), indexing="ij")
        world = surface.origin + np.column_stack([i.ravel(), j.ravel()]) @ surface.rotation[:, :2].T
        pruned = _covered(environment, surface.index, world, 0.5, bounds)
        assert np.array_equal(pruned, _covered(environment, surface.index, world, 0.5, unbounded))
        covered += int(pruned.sum())
    assert covered > 100     # the scenes' surfaces do cover one another
