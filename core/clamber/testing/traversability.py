"""Contract checks of the Ch. V interfaces: :class:`TraversabilityModel` and :class:`Segmenter`.

* :func:`check_traversability_model` — on an open 4 m × 4 m floor: predictions
  ``(n, D, M)`` for ``D = len(cls.directions)`` and the four modes, finite,
  ≥ 0, deterministic, a row independent of the rest of the batch, an empty
  batch ``(0, D, M)``; a window with no foothold predicts ~0 and the floor's
  centre the top of the model's range (feet only).
* :func:`check_segmenter` — on random guiding paths: the segments cover the
  path in order without gaps, each spans one mode and starts at every mode
  change, methods are ``pfs`` / ``ra``, each goal region lies about its last
  torso cell; deterministic.
"""
from __future__ import annotations

import math

import numpy as np

from clamber.interfaces import CONTACT_MODES, GuidingPath, PlanningContext, Segmenter, TraversabilityModel
from clamber.interfaces.segmenter import SEGMENT_METHODS


def open_floor_context(robot: str = "talos") -> PlanningContext:
    """A planning context on a flat 4 m × 4 m floor centred on the origin, start at its centre."""
    from clamber.formats.environment import environment_from_document
    from clamber.model.robot import load_robot
    from clamber.scenes._build import box_top, document, foot_stance, goal, ground

    scene = document("open_floor", [ground(box_top(-2.0, 2.0, -2.0, 2.0))], foot_stance(), goal(1.0, 0.0, 0.0))
    return PlanningContext(environment_from_document(scene), load_robot(robot), 0)


def check_traversability_model(cls: type[TraversabilityModel], context: PlanningContext | None = None,
                               zero: float = 1e-3) -> None:
    """The :class:`TraversabilityModel` contract (``context``: an open floor by default, see module docstring)."""
    context = context or open_floor_context()
    model = cls(cls.Config(), context)
    environment = context.environment
    directions = np.asarray(cls.directions, dtype=float)
    assert directions.ndim == 2 and directions.shape[1] == 3 and len(directions), "directions must be (D, 3), D ≥ 1"
    d, m = len(directions), len(CONTACT_MODES)
    rng = np.random.default_rng(0)
    inside = np.column_stack([rng.uniform(-1.2, 1.2, 12), rng.uniform(-1.2, 1.2, 12),
                              rng.choice(np.radians(np.arange(0, 360, 30)), 12)])
    off_map = np.array([[6.0, 6.0, 0.0], [-7.0, 0.5, math.pi / 2]])
    centre = np.array([[0.0, 0.0, 0.0]])
    windows = np.concatenate([centre, inside, off_map])
    out = np.asarray(model.predict(environment, windows), dtype=float)
    assert out.shape == (len(windows), d, m), f"predict must be (n, D, M) = {(len(windows), d, m)}, got {out.shape}"
    assert np.all(np.isfinite(out)) and np.all(out >= 0.0), "predictions finite and >= 0"
    assert np.array_equal(np.asarray(model.predict(environment, windows)), out), "predictions must be deterministic"
    subset = [0, 3, len(windows) - 1]
    assert np.allclose(np.asarray(model.predict(environment, windows[subset])), out[subset]), \
        "a window's prediction must not depend on the rest of the batch"
    assert np.asarray(model.predict(environment, np.zeros((0, 3)))).shape == (0, d, m)
    assert np.all(out[-2:] <= zero), f"a window with no foothold must predict ~0, got {out[-2:].max()}"
    top = out[0, :, 0]
    assert np.all(top > zero), "an open floor must be traversable in every direction"
    assert np.all(top >= out[:, :, 0].max(axis=0) * (1.0 - 1e-6)), \
        "the centre of an open floor must predict the top of the model's range (feet only)"


def random_paths(count: int = 20, seed: int = 0) -> list[GuidingPath]:
    """Guiding paths of 1–40 edges with runs of random modes and Δg_tr ∈ (0, 1]."""
    rng = np.random.default_rng(seed)
    paths = []
    for k in range(count):
        edges = 1 if k == 0 else int(rng.integers(2, 41))
        modes = np.repeat(rng.integers(0, len(CONTACT_MODES), edges), rng.integers(1, 12, edges))[:edges]
        cost = np.where(rng.random(edges) < 0.5, rng.uniform(0.0, 0.2, edges), rng.uniform(0.3, 1.0, edges))
        steps = np.column_stack([np.full(edges, 0.15), rng.choice([-0.15, 0.0, 0.15], edges),
                                 rng.choice([-math.pi / 6, 0.0, math.pi / 6], edges)])
        poses = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
        paths.append(GuidingPath(poses, modes.astype(int), np.maximum(cost, 1e-6)))
    return paths


def check_segmenter(cls: type[Segmenter], context: PlanningContext | None = None, paths: int = 20) -> None:
    """The :class:`Segmenter` contract on :func:`random_paths` (see module docstring)."""
    context = context or open_floor_context()
    segmenter = cls(cls.Config(), context)
    for path in random_paths(paths):
        segments = segmenter.segment(path)
        n = len(path.poses)
        assert segments, "a path with edges has at least one segment"
        assert segments[0].start == 0 and segments[-1].end == n - 1, "segments must cover the whole path"
        for a, b in zip(segments, segments[1:]):
            assert a.end == b.start, "segments must follow each other without gaps or overlaps"
        changes = set((np.flatnonzero(path.modes[1:] != path.modes[:-1]) + 1).tolist())
        assert changes <= {s.start for s in segments}, "a segment must start at every mode change"
        for s in segments:
            assert s.start < s.end and np.all(path.modes[s.start:s.end] == s.mode), "one mode per segment"
            assert s.method in SEGMENT_METHODS, s.method
            assert s.goal.radius > 0.0 and np.allclose(s.goal.position[:2], path.poses[s.end][:2]), \
                "the goal region lies about the segment's last torso cell"
        again = segmenter.segment(path)
        assert [(s.start, s.end, s.mode, s.method) for s in again] == \
            [(s.start, s.end, s.mode, s.method) for s in segments], "segmentation must be deterministic"


__all__ = ["check_segmenter", "check_traversability_model", "open_floor_context", "random_paths"]
