"""The traversability features of torso windows (Ch. V §5.5, Eqs. 5.6–5.7, Alg. 5), for many windows at once.

For a torso window ``p_t = (x, y, θ)`` and a torso direction ``v``:

* the foot score (Alg. 5 lines 4–11) ``S_f = Σ_{α ∈ A(v)} S(t_lf) S(t_rf) S(t_ex)``,
  each foot's Eq. 5.6 clearance score read from the XY foot grid at the
  nearest contact point to ``T_{p_t} t``;
* the palm scores (lines 12–17): rays from the shoulders (``(0, ±0.3, 1.45)``
  m above the ground in the torso frame) at pitch −100…100° (step 10°, from
  the torso's lateral axis towards its front) × yaw {−20, 0, 20}° (above the
  horizontal); a ray whose first palm surface lies 0.3–0.65 m away adds the
  Eq. 5.6 *clearance* score of the contact point it hits (palm radii
  0.07 / 0.122 m) to the torso quadrant of that point: Q1 front-left, Q2
  back-left, Q3 back-right, Q4 front-right (so Eq. 5.7's left palm reads
  S_p1, S_p2 and the right palm S_p3, S_p4). The released C++ adds an
  orientation score here by mistake (an inverted ``strcmp``); this is the
  clearance score of the text.

Eq. 5.7's vector per mode is :meth:`WindowFeatures.vectors`. Everything is
computed for a whole batch of windows: one gather of the foot grid per window
heading, one sparse product for the sums over A(v), batched ray casts.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import sparse

from clamber.interfaces.segmenter import CONTACT_MODES
from clamber.model.robot import RobotModel
from clamber.model.spatial import SurfaceIndex
from clamber.model.types import FEET, HANDS, Environment
from clamber_traversability.contact_points import (
    PALM_KINDS,
    ContactPointGrids,
    FootScoreGrid,
    clearance_score,
    contact_point_grids,
    foot_score_grid,
)
from clamber_traversability.step_model import TranslationTuples, core_step_model, translation_tuples

#: Windows per chunk of :meth:`TraversabilityFeatures.compute` (a deadline is checked between chunks).
CHUNK = 4096

#: Which palm quadrants each mode's vector holds (Eq. 5.7), by mode index of ``CONTACT_MODES``.
MODE_QUADRANTS: tuple[tuple[int, ...], ...] = ((), (0, 1), (2, 3), (0, 1, 2, 3))


@dataclass(frozen=True)
class FeatureSettings:
    """The constants of §5.5: the dissertation's robot (ESCHER) by default, a robot's own by :meth:`from_robot`."""

    foot_clearance: tuple[float, float] = (0.0675, 0.142)
    palm_clearance: tuple[float, float] = (0.07, 0.122)
    contact_resolution: float = 0.025
    cover: float = 0.5
    torso_resolution: float = 0.15
    shoulders: tuple[tuple[float, float, float], tuple[float, float, float]] = ((0.0, 0.3, 1.45),
                                                                                (0.0, -0.3, 1.45))
    palm_pitch_deg: tuple[float, ...] = tuple(float(p) for p in range(-100, 101, 10))
    palm_yaw_deg: tuple[float, ...] = (-20.0, 0.0, 20.0)
    palm_length: tuple[float, float] = (0.3, 0.65)
    foot_max_tilt_deg: float = 40.0
    steps: tuple[tuple[float, float, float], ...] = field(
        default_factory=lambda: tuple(tuple(float(v) for v in step) for step in core_step_model()))

    @staticmethod
    def from_robot(robot: RobotModel, **overrides: Any) -> "FeatureSettings":
        """The robot's own geometry: r_ins / r_cir of its foot and palm rectangles (half width, half diagonal),
        its shoulders above the soles (Eq. 3.1 torso frame plus ``torso_height``) and its palm reach."""
        def radii(end_effector: str) -> tuple[float, float]:
            length, width = robot.end_effectors[end_effector].size
            return 0.5 * min(length, width), 0.5 * math.hypot(length, width)

        shoulders = tuple((float(p[0]), float(p[1]), float(p[2]) + robot.torso_height)
                          for p in (robot.shoulders[hand] for hand in HANDS))
        values: dict[str, Any] = dict(foot_clearance=radii(FEET[0]), palm_clearance=radii(HANDS[0]),
                                      shoulders=shoulders, palm_length=tuple(robot.reach.palm_distance))
        values.update(overrides)
        return FeatureSettings(**values)

    @staticmethod
    def of_geometry(geometry: str, robot: RobotModel, **overrides: Any) -> "FeatureSettings":
        """``text``: the dissertation's radii and shoulders; ``robot``: :meth:`from_robot`."""
        return FeatureSettings.from_robot(robot, **overrides) if geometry == "robot" else FeatureSettings(**overrides)


@dataclass(frozen=True)
class WindowFeatures:
    """The features of ``n`` windows (Alg. 5's output and what the guiding path needs besides).

    Attributes
    ----------
    foot
        ``(n, D)`` S_f per torso direction.
    palm
        ``(n, 4)`` S_p[1..4].
    combinations
        ``(n,)`` ``|Γ|``: the start foot combinations (Eq. 5.5) with both feet on a non-zero score.
    reach
        ``(n, 2)`` whether the left / right palm ray set hits a palm surface within its valid length.
    """

    foot: np.ndarray
    palm: np.ndarray
    combinations: np.ndarray
    reach: np.ndarray

    def vectors(self, mode: int) -> np.ndarray:
        """Eq. 5.7: ``(n, D, 1 + q)`` ``[S_f, S_p[i] for the mode's quadrants]``."""
        quadrants = self.palm[:, list(MODE_QUADRANTS[mode])]
        n, d = self.foot.shape
        palms = np.broadcast_to(quadrants[:, None, :], (n, d, quadrants.shape[1]))
        return np.concatenate([self.foot[:, :, None], palms], axis=2)

    def mode_allowed(self) -> np.ndarray:
        """``(n, M)`` whether each mode's palms can reach a surface from the window."""
        left, right = self.reach[:, 0], self.reach[:, 1]
        return np.column_stack([np.ones_like(left), left, right, left & right])


class FeaturesStopped(Exception):
    """The deadline of :meth:`TraversabilityFeatures.compute` passed between two chunks of windows."""


class TraversabilityFeatures:
    """The feature computer of one environment: its contact-point grids, foot grid and A(v), built once."""

    def __init__(self, environment: Environment, settings: FeatureSettings | None = None) -> None:
        self.environment = environment
        self.settings = settings = settings or FeatureSettings()
        self.grids: ContactPointGrids = contact_point_grids(environment, settings.contact_resolution, settings.cover)
        self.feet: FootScoreGrid = foot_score_grid(environment, self.grids, *settings.foot_clearance,
                                                   max_tilt=math.radians(settings.foot_max_tilt_deg))
        self.tuples: TranslationTuples = translation_tuples(np.asarray(settings.steps, dtype=float),
                                                            settings.torso_resolution)
        positions = self.tuples.feet().reshape(-1, 2)
        combos = self.tuples.combinations[:, :, :2].reshape(-1, 2)
        # foot positions snapped to the contact-point grid in the torso frame (exact for headings at multiples
        # of 90°, within one grid step of the turned point otherwise): 665 distinct spots instead of 1854
        snapped = np.floor(np.concatenate([positions, combos]) / settings.contact_resolution + 0.5)
        unique, inverse = np.unique(snapped.astype(np.intp), axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        self._positions = unique * settings.contact_resolution     # (U, 2) torso-frame foot positions
        tuple_feet = inverse[:len(positions)].reshape(-1, 3)
        self._combo_feet = inverse[len(positions):].reshape(-1, 2)  # (G, 2) left, right
        g, d = len(self.tuples.combinations), len(self.tuples.directions)
        columns = self.tuples.combination * d + self.tuples.direction
        # (combination, direction) <- moved foot, as counts: the step yaws land one foot on one spot three times
        self._sum = sparse.csr_matrix((np.ones(len(columns), dtype=np.float32), (columns, tuple_feet[:, 2])),
                                      shape=(g * d, len(unique)))
        self._sum.sum_duplicates()
        assert np.all(self._combo_feet[self.tuples.combination] == tuple_feet[:, :2])
        # the palm surfaces and every surface's world bounding box (lower, upper), for the ray casts of each chunk
        self._palms = np.array([p.kind in PALM_KINDS for p in environment.surfaces], dtype=bool)
        self._bounds = np.array([np.r_[p.vertices.min(axis=0), p.vertices.max(axis=0)]
                                 for p in environment.surfaces]).reshape(-1, 6)

    @property
    def directions(self) -> np.ndarray:
        """``(D, 2)`` the torso directions v (m, torso frame)."""
        return self.tuples.directions

    def compute(self, windows: np.ndarray, deadline: float | None = None, chunk: int = CHUNK) -> WindowFeatures:
        """The features of ``windows`` ``(n, 3)`` ``(x, y, θ)`` (m, m, rad), ``chunk`` windows at a time.

        Raises :class:`FeaturesStopped` when the ``deadline`` (``time.monotonic()``
        seconds) has passed before a chunk: nothing is returned then. Where the
        windows of one position are contiguous (:meth:`TorsoGrid.windows` order)
        the features do not depend on ``chunk``.
        """
        windows = np.asarray(windows, dtype=float).reshape(-1, 3)
        # chunks begin where the window position changes, so that a cell's headings (the twins of
        # :meth:`palm_scores`) stay together and the chunks give the features of the one batch
        firsts = np.r_[0, np.flatnonzero(np.any(windows[1:, :2] != windows[:-1, :2], axis=1)) + 1, len(windows)]
        cuts = np.unique(np.r_[firsts[np.searchsorted(firsts, np.arange(0, len(windows), max(int(chunk), 1)))],
                               len(windows)])
        parts = []
        for begin, end in zip(cuts[:-1], cuts[1:]):
            if deadline is not None and time.monotonic() >= deadline:
                raise FeaturesStopped(f"time limit reached after {begin} of {len(windows)} windows")
            part = windows[begin:end]
            foot, combinations, height = self.foot_scores(part)
            palm, reach = self.palm_scores(part, height)
            parts.append((foot, palm, combinations, reach))
        if not parts:
            return WindowFeatures(np.zeros((0, len(self.directions))), np.zeros((0, 4)), np.zeros(0, dtype=np.intp),
                                  np.zeros((0, 2), dtype=bool))
        return WindowFeatures(*(np.concatenate(arrays) for arrays in zip(*parts)))

    def foot_scores(self, windows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Alg. 5 lines 4–11: ``S_f`` ``(n, D)``, ``|Γ|`` ``(n,)`` and the ground height (m, NaN: none) ``(n,)``.

        The height is the mean foot-grid height under the start feet of Γ.
        """
        n, g, d = len(windows), len(self.tuples.combinations), len(self.tuples.directions)
        foot = np.zeros((n, d))
        combinations = np.zeros(n, dtype=np.intp)
        height = np.full(n, np.nan)
        grid = self.feet
        score, heights = grid.score.astype(np.float32).ravel(), grid.height.ravel()
        ny = grid.score.shape[1]
        base = grid.cell(windows[:, :2])
        on_grid = np.all((base >= grid.margin) & (base < np.array(grid.score.shape) - grid.margin), axis=1)
        base_flat = base[:, 0] * ny + base[:, 1]
        headings = np.round(np.mod(windows[:, 2], 2 * math.pi), 9)
        for heading in np.unique(headings[on_grid]):
            rows = np.flatnonzero((headings == heading) & on_grid)
            c, s = math.cos(heading), math.sin(heading)
            turned = self._positions @ np.array([[c, s], [-s, c]])
            offset = np.floor(turned / grid.resolution + 0.5).astype(np.intp)
            flat = (offset[:, 0] * ny + offset[:, 1])[:, None] + base_flat[None, rows]   # (U, r)
            scores = score[flat]
            pair = scores[self._combo_feet[:, 0]] * scores[self._combo_feet[:, 1]]     # (G, r)
            moved = self._sum @ scores                                                  # (G·D, r)
            foot[rows] = np.einsum("gdr,gr->rd", moved.reshape(g, d, len(rows)), pair)
            combinations[rows] = np.count_nonzero(pair > 0.0, axis=0)
            standing = heights[flat[self._combo_feet.ravel()]]
            seen = np.isfinite(standing)
            height[rows] = np.where(seen.any(axis=0), np.where(seen, standing, 0.0).sum(axis=0)
                                    / np.maximum(seen.sum(axis=0), 1), np.nan)
        return foot, combinations, height

    def palm_scores(self, windows: np.ndarray, height: np.ndarray,
                    tile: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
        """Alg. 5 lines 12–17: ``S_p`` ``(n, 4)`` and the palm reach ``(n, 2)`` (left, right).

        Where the shoulders sit on the torso's lateral axis (``(0, ±s, z)``, the
        text's robot), the right hand of a window casts exactly the rays of the
        left hand of the same cell turned by π, so only left hands are cast,
        once per distinct window of the batch and its turned twin.
        """
        windows = np.asarray(windows, dtype=float).reshape(-1, 3)
        n = len(windows)
        (lx, ly, lz), (rx, ry, rz) = self.settings.shoulders
        if lx == rx == 0.0 and ly == -ry and lz == rz and n:
            twins = windows + np.array([0.0, 0.0, math.pi])
            both = np.concatenate([windows, twins])
            key = np.column_stack([both[:, :2], np.mod(both[:, 2], 2 * math.pi)])
            _, first, inverse = np.unique(np.round(key, 6), axis=0, return_index=True, return_inverse=True)
            inverse = inverse.reshape(-1)
            heights = np.concatenate([height, height])
            scores, reached = self._hand_scores(both[first], heights[first], 0, tile)
            left, right = inverse[:n], inverse[n:]
            palm = np.column_stack([scores[left, 0], scores[left, 1], scores[right, 0], scores[right, 1]])
            return palm, np.column_stack([reached[left], reached[right]])
        left_scores, left_reach = self._hand_scores(windows, height, 0, tile)
        right_scores, right_reach = self._hand_scores(windows, height, 1, tile)
        palm = np.column_stack([left_scores, right_scores[:, ::-1]])
        return palm, np.column_stack([left_reach, right_reach])

    def _hand_scores(self, windows: np.ndarray, height: np.ndarray, hand: int,
                     tile: float) -> tuple[np.ndarray, np.ndarray]:
        """One hand's palm scores ``(n, 2)`` ahead of / behind the torso and its reach ``(n,)``.

        Rays are cast ``tile`` m by ``tile`` m, only from windows with a ground
        ``height``, against the palm surfaces whose bounds come within the
        rays' reach of the tile. A hit on the torso's lateral axis counts half
        ahead, half behind.
        """
        settings = self.settings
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
        palms, bounds = self._palms, self._bounds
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
            found, points, distance = cast_rays(self.environment.index, candidates, origin, direction.reshape(-1, 3),
                                                high, bounds[candidates], rays)
            hit = np.flatnonzero((found >= 0) & (distance >= low))
            if not len(hit):
                continue
            window = hit // rays
            value = clearance_score(self.grids.lookup(self.environment, found[hit], points[hit]), r_ins, r_cir)
            ahead = c[window] * (points[hit, 0] - x[window]) + s[window] * (points[hit, 1] - y[window])
            share = np.where(np.abs(ahead) <= 1e-9, 0.5, (ahead > 0.0).astype(float))
            np.add.at(scores, (rows[window], 0), value * share)
            np.add.at(scores, (rows[window], 1), value * (1.0 - share))
            reach[rows[window]] = True
        return scores, reach


_CACHE: list[tuple[Environment, FeatureSettings, TraversabilityFeatures, bytes | None, WindowFeatures | None]] = []


def window_features(environment: Environment, windows: np.ndarray, settings: FeatureSettings | None = None,
                    deadline: float | None = None) -> tuple[TraversabilityFeatures, WindowFeatures]:
    """The feature computer of ``environment`` and the features of ``windows``, remembered for the last query.

    The guiding path and a feature-based model read the same windows of the
    same environment one after the other; the second call is a look-up. The
    computer of the two most recent environments is kept. ``deadline``: see
    :meth:`TraversabilityFeatures.compute` (a stopped computation leaves nothing remembered but the computer).
    """
    settings = settings or FeatureSettings()
    windows = np.ascontiguousarray(windows, dtype=float).reshape(-1, 3)
    key = windows.tobytes()
    for position, (env, known, computer, last, result) in enumerate(_CACHE):
        if env is environment and known == settings:
            if last != key or result is None:
                result, last = computer.compute(windows, deadline), key
                _CACHE[position] = (env, known, computer, last, result)
            return computer, result
    computer = TraversabilityFeatures(environment, settings)
    _CACHE.insert(0, (environment, settings, computer, None, None))
    del _CACHE[2:]
    result = computer.compute(windows, deadline)
    _CACHE[0] = (environment, settings, computer, key, result)
    return computer, result


def cast_rays(index: SurfaceIndex, candidates: np.ndarray, origins: np.ndarray, directions: np.ndarray,
              length: float, bounds: np.ndarray, shared: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first of the ``candidates`` surfaces each ray (unit ``directions`` ``(r, 3)``, ray ``i`` from
    ``origins[i // shared]``) hits from its free side within ``length``; ``bounds`` ``(k, 6)`` are the
    candidates' world bounding boxes (lower, upper).

    Returns surface indices (−1 where none), hit points (NaN where none) and
    distances (+inf where none), as :meth:`SurfaceIndex.raycast_batch` does,
    testing the polygons only where a ray meets their plane in range.
    """
    normals = index.normals[candidates]
    offsets = np.einsum("ij,ij->i", index.origins[candidates], normals)
    # every (ray, plane) pair in float32 without a division: t = reach / facing ∈ [0, length] with facing < 0
    # is reach ≤ 0 and reach ≥ length · facing (a margin of 1e-4 m each side); the pairs kept are redone exactly.
    # reach is one per (origin, plane): the ``shared`` rays of an origin read it broadcast
    normals32 = normals.astype(np.float32)
    facing = (directions.astype(np.float32) @ normals32.T).reshape(len(origins), shared, len(candidates))
    reach = (offsets.astype(np.float32)[None, :] - origins.astype(np.float32) @ normals32.T)[:, None, :]
    # and the plane counts only where the surface's bounding box lies within ``length`` of the origin and
    # overlaps the heights the rays reach (every ray of the origin, with a margin of 1e-4 m)
    gap = np.maximum(np.maximum(bounds[None, :, :3] - origins[:, None, :], origins[:, None, :] - bounds[None, :, 3:]),
                     0.0)
    rise = length * np.array([min(directions[:, 2].min(), 0.0), max(directions[:, 2].max(), 0.0)])
    near = ((np.einsum("wkc,wkc->wk", gap, gap) <= (length + 1e-4) ** 2)
            & (bounds[None, :, 5] >= origins[:, None, 2] + rise[0] - 1e-4)
            & (bounds[None, :, 2] <= origins[:, None, 2] + rise[1] + 1e-4))
    reach = np.where(near[:, None, :], reach, np.float32(1.0))
    ray, which = np.divmod(np.flatnonzero((reach <= 1e-4) & (facing < -1e-7) & (reach >= (length + 1e-4) * facing)),
                           len(candidates))   # (flat indices: several times faster than a 2-D nonzero)
    start = origins[ray // shared]
    facing64 = np.einsum("ij,ij->i", directions[ray], normals[which])
    distance = (offsets[which] - np.einsum("ij,ij->i", start, normals[which])) / facing64
    exact = (facing64 < -1e-9) & (distance >= 0.0) & (distance <= length)
    ray, which, distance = ray[exact], which[exact], distance[exact]
    points = start[exact] + distance[:, None] * directions[ray]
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
    found = np.full(len(directions), -1)
    hits = np.full((len(directions), 3), np.nan)
    distances = np.full(len(directions), np.inf)
    found[ray[first]] = surface[first]
    hits[ray[first]] = points[first]
    distances[ray[first]] = distance[first]
    return found, hits, distances


__all__ = ["CONTACT_MODES", "FeatureSettings", "MODE_QUADRANTS", "TraversabilityFeatures", "WindowFeatures",
           "FeaturesStopped", "cast_rays", "window_features"]
