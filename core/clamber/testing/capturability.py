"""Contract check of :class:`~clamber.interfaces.capturability_model.CapturabilityModel` (Ch. VII)."""
from __future__ import annotations

import numpy as np

from clamber.interfaces import PlanningContext
from clamber.interfaces.capturability_model import CaptureOption, CapturabilityModel, CaptureQueries
from clamber.model.types import LEFT_FOOT, LEFT_HAND, RIGHT_FOOT, RIGHT_HAND, Contact, Stance, State


def _palms(context: PlanningContext) -> dict[str, Contact]:
    """One palm contact per hand the default transition model finds from the start stance."""
    from clamber.builtin.transition import ContactProjection

    model = ContactProjection(ContactProjection.Config(), context)
    out: dict[str, Contact] = {}
    for transition in model.candidates(State(context.environment.start)):
        hand = transition.action.end_effector
        if hand in (LEFT_HAND, RIGHT_HAND) and hand not in out:
            out[hand] = transition.child.stance[hand]
    return out


def capture_queries(context: PlanningContext, pushes: np.ndarray) -> CaptureQueries:
    """Capture queries from the start stance standing on its right foot, every option it offers, per push.

    Each push (a row of ``pushes``, m/s) gives a zero-step query, an other-foot
    query (the start's left foot) and, where the transition model finds a palm
    contact, the same-side (left) and opposite-side (right) palm queries; the
    CoM is the stance's nominal CoM above the right foot, ``k₀ = 0``.
    """
    start = context.environment.start
    foot = start[RIGHT_FOOT]
    standing = Stance({RIGHT_FOOT: foot})
    com = foot.position + np.array([0.0, 0.0, context.robot.com_height])
    palms = _palms(context)
    options: list[tuple[CaptureOption, Contact | None]] = [(CaptureOption.ZERO_STEP, None),
                                                           (CaptureOption.OTHER_FOOT, start[LEFT_FOOT])]
    if LEFT_HAND in palms:
        options.append((CaptureOption.SAME_SIDE_PALM, palms[LEFT_HAND]))
    if RIGHT_HAND in palms:
        options.append((CaptureOption.OPPOSITE_SIDE_PALM, palms[RIGHT_HAND]))
    rows = [(option, capture, push) for push in np.asarray(pushes, dtype=float) for option, capture in options]
    n = len(rows)
    return CaptureQueries([standing] * n, np.array([int(o) for o, _, _ in rows], dtype=np.int64),
                          [c for _, c, _ in rows], np.tile(com, (n, 1)),
                          np.array([context.robot.mass * p for _, _, p in rows]).reshape(n, 3), np.zeros((n, 3)))


def _subset(queries: CaptureQueries, rows: np.ndarray) -> CaptureQueries:
    return CaptureQueries([queries.standing[i] for i in rows], np.asarray(queries.option)[rows],
                          [queries.capture[i] for i in rows], queries.com[rows], queries.linear_momentum[rows],
                          queries.angular_momentum[rows])


def check_capturability_model(cls: type[CapturabilityModel], context: PlanningContext) -> None:
    """Shape, range, determinism, batch independence and the standing-still case of the contract.

    Built as ``cls(cls.Config(), context)``. On the start stance of
    ``context`` (a flat walkable scene) standing on one foot: the output is
    ``(n,)`` floats in [0, 1] for every option, the same on a second call,
    the same row by row for a reordered sub-batch and for single queries, an
    empty batch gives ``(0,)``, and standing still (zero momentum) is
    zero-step capturable (P > 0.5).
    """
    model = cls(cls.Config(), context)
    pushes = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, -0.5, 0.1], [1.0, 0.4, 0.0]])
    queries = capture_queries(context, pushes)
    p = np.asarray(model.probability(queries))
    n = len(queries.standing)
    assert p.shape == (n,), f"probability shape {p.shape}, expected ({n},)"
    assert np.issubdtype(p.dtype, np.floating) and np.all(np.isfinite(p)), "probabilities must be finite floats"
    assert np.all((p >= 0.0) & (p <= 1.0)), f"probabilities outside [0, 1]: {p}"
    assert np.array_equal(p, np.asarray(model.probability(queries))), "probability is not deterministic"
    rows = np.arange(n)[::-1][::2]
    assert np.allclose(np.asarray(model.probability(_subset(queries, rows))), p[rows], atol=1e-6), \
        "a row's probability depends on the rest of the batch"
    for i in (0, n - 1):
        assert np.allclose(np.asarray(model.probability(_subset(queries, np.array([i])))), p[[i]], atol=1e-6), \
            f"query {i} alone gives another probability than in the batch"
    empty = np.asarray(model.probability(_subset(queries, np.zeros(0, dtype=np.int64))))
    assert empty.shape == (0,), f"an empty batch gives shape {empty.shape}, expected (0,)"
    zero_step_still = int(np.flatnonzero(np.asarray(queries.option) == CaptureOption.ZERO_STEP)[0])
    assert p[zero_step_still] > 0.5, \
        f"standing still on flat ground is not zero-step capturable (P = {p[zero_step_still]:.3f})"


__all__ = ["capture_queries", "check_capturability_model"]
