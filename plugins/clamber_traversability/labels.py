"""Traversability ground truth (Ch. V §5.5, Alg. 4): ``|Γ+|`` of a window, direction and mode.

For a torso window ``p_t``, a direction ``v`` and a mode ``m``:

1. Γ (``GetFeasibleFootstepCombinations``): the foot pairs of Eq. 5.5 about
   ``p_t`` whose both feet project onto a foot surface (the core transition
   model's vertical projection, footprints snapped inside as it does);
2. for each γ ∈ Γ, ``ContactSequenceExists``: PFS from the stance γ to the
   torso cell of ``p_t + v`` (the feet mid-point within half a cell of
   ``p_t + R(θ) v`` itself, at the height of the surface under it or, over a
   gap, of those within half a cell: :func:`goal_height` — not of a
   global grid's cell, which would move the target by up to half a cell from
   the move the features describe) using only the
   mode's palms, with at most ``palm_limit`` palm contacts per expansion
   (n_p,lim) and ``max_expansions`` expansions: "the planner returns failure
   only when the search tree is exhausted" within that budget;
3. ``|Γ+|`` = how many γ succeed (:class:`LabelResult`; ``max_starts`` tries an
   evenly spaced subset and scales the count, for quick runs only).

PFS is composed through the registry (``context.strategies``): search
``astar``, transition ``contact_projection`` (restricted to the mode's end
effectors by :class:`ModeTransitions`), feasibility ``quasistatic``, edge
cost ``distance``, heuristic ``euclidean`` — so the label is the core
planner's verdict, and a plugin's strategy can replace any of them by name.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from clamber.builtin.transition import frames_from_normals_and_headings, snap_inside
from clamber.interfaces import PlanningContext, SearchLimits, TransitionModel
from clamber.interfaces.segmenter import CONTACT_MODES
from clamber.model.geometry import rectangle_corners
from clamber.model.types import FEET, HANDS, Contact, Goal, Stance, State, Transition
from clamber_traversability.features import MODE_QUADRANTS
from clamber_traversability.step_model import core_step_model, foot_combinations

#: The palms each mode may use (CONTACT_MODES order).
MODE_HANDS: tuple[tuple[str, ...], ...] = ((), (HANDS[0],), (HANDS[1],), HANDS)
assert len(MODE_HANDS) == len(CONTACT_MODES) == len(MODE_QUADRANTS)


@dataclass(frozen=True)
class LabelSettings:
    """Alg. 4's budget per start combination and the strategies PFS is composed of (registry names)."""

    max_expansions: int = 200
    time_limit: float = 5.0
    palm_limit: int = 8
    step_height_max: float = 0.3
    steps: tuple[tuple[float, float, float], ...] | None = None   # Γ's step model; None: the core's (Eq. 5.5)
    max_starts: int = 0   # > 0: try only this many evenly spaced pairs of Γ (quick runs; 0: Alg. 4)
    strategies: tuple[tuple[str, str], ...] = (("search", "astar"), ("feasibility", "quasistatic"),
                                              ("edge_cost", "distance"), ("heuristic", "euclidean"))


class LabelResult(NamedTuple):
    """Alg. 4's outcome: useful start pairs among those ``tried`` of the window's ``total`` = ``|Γ|``."""

    useful: int
    tried: int
    total: int

    @property
    def estimate(self) -> float:
        """``|Γ+|``: ``useful`` when every pair was tried, else ``total · useful / tried``."""
        return float(self.useful) if self.tried == self.total else \
            (self.total * self.useful / self.tried if self.tried else 0.0)


class ModeTransitions(TransitionModel):
    """A transition model that passes on another's candidates for the feet and the mode's palms only,
    at most ``palm_limit`` palm candidates per expansion (n_p,lim of §5.5). Built by :func:`label`, not
    registered."""

    def __init__(self, inner: TransitionModel, hands: tuple[str, ...], palm_limit: int) -> None:
        super().__init__(inner.config, inner.context)
        self.inner, self.hands, self.palm_limit = inner, hands, palm_limit

    def stride_max(self) -> float | None:
        """The inner model's bound: dropping candidates never lengthens a stride."""
        return self.inner.stride_max()

    def candidates(self, state: State) -> list[Transition]:
        out, palms = [], 0
        for t in self.inner.candidates(state):
            moved = t.action.end_effector
            if moved in FEET:
                out.append(t)
            elif moved in self.hands and palms < self.palm_limit:
                out.append(t)
                palms += 1
        return out


def feasible_combinations(context: PlanningContext, window: np.ndarray, steps: np.ndarray | None = None,
                          step_height_max: float = 0.3) -> list[Stance]:
    """Γ of Alg. 4 at ``window`` ``(x, y, θ)``: the Eq. 5.5 pairs with both feet on a surface."""
    environment = context.environment
    index = environment.index
    combos = foot_combinations(core_step_model() if steps is None else steps)
    x, y, theta = (float(v) for v in window)
    c, s = math.cos(theta), math.sin(theta)
    feet = combos.reshape(-1, 3)
    xy = np.column_stack([x + c * feet[:, 0] - s * feet[:, 1], y + s * feet[:, 0] + c * feet[:, 1]])
    found, heights = index.project_down_batch(xy, 0.0, np.inf)
    both = (found.reshape(-1, 2) >= 0).all(axis=1)
    pairs = np.flatnonzero(both & (np.abs(np.diff(heights.reshape(-1, 2), axis=1)[:, 0]) <= step_height_max))
    if not len(pairs):
        return []
    rows = np.column_stack([2 * pairs, 2 * pairs + 1]).ravel()
    yaw = theta + feet[rows, 2]
    rotations = frames_from_normals_and_headings(index.normals[found[rows]], np.cos(yaw), np.sin(yaw))
    positions = np.column_stack([xy[rows], heights[rows]])
    corners = np.stack([rectangle_corners(context.robot.end_effectors[f].size) for f in FEET])
    mover = np.tile([0, 1], len(pairs))
    positions = snap_inside(index, found[rows], positions, rotations, corners, mover, 0.06)
    out = []
    for k in range(len(pairs)):
        contacts = {foot: Contact(foot, positions[2 * k + side], rotations[2 * k + side],
                                  int(found[rows[2 * k + side]])) for side, foot in enumerate(FEET)}
        out.append(Stance(contacts))
    return out


def label(context: PlanningContext, window: np.ndarray, direction: np.ndarray, mode: int,
          settings: LabelSettings | None = None, resolution: float = 0.15) -> LabelResult:
    """Alg. 4 for ``window`` ``(x, y, θ)``, torso-frame ``direction`` ``(dx, dy)`` (m) and ``mode``."""
    settings = settings or LabelSettings()
    if context.strategies is None:
        raise ValueError("labels need the registry: PlanningContext(strategies=build_registry())")
    x, y, theta = (float(v) for v in window)
    c, s = math.cos(theta), math.sin(theta)
    target = np.array([x + c * direction[0] - s * direction[1], y + s * direction[0] + c * direction[1]])
    height = goal_height(context.environment.index, target, resolution / 2)
    steps = None if settings.steps is None else np.asarray(settings.steps, dtype=float)
    starts = feasible_combinations(context, window, steps, settings.step_height_max)
    total = len(starts)
    if settings.max_starts and total > settings.max_starts:
        starts = [starts[i] for i in np.unique(np.linspace(0, total - 1, settings.max_starts).astype(int))]
    if height is None:
        return LabelResult(0, len(starts), total)
    goal = Goal(np.array([target[0], target[1], height]), resolution / 2)
    useful = 0
    for stance in starts:
        environment = dataclasses.replace(context.environment, start=stance, goal=goal)
        useful += contact_sequence_exists(PlanningContext(environment, context.robot, context.seed,
                                                          strategies=context.strategies), mode, settings)
    return LabelResult(useful, len(starts), total)


def goal_height(index: Any, target: np.ndarray, radius: float) -> float | None:
    """Height of the goal region about ``target`` (XY): the surface under it, else (a gap between two surfaces,
    where feet on either side still put their mid-point over the target) the median height of the surfaces
    under 16 points on the circles of ``radius / 2`` and ``radius``; ``None`` when none lies within ``radius``."""
    angles = np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False)
    ring = np.concatenate([r * np.column_stack([np.cos(angles), np.sin(angles)]) for r in (radius / 2, radius)])
    found, heights = index.project_down_batch(np.vstack([target, target + ring]), 0.0, np.inf)
    if found[0] >= 0:
        return float(heights[0])
    hits = heights[1:][found[1:] >= 0]
    return float(np.median(hits)) if len(hits) else None


def contact_sequence_exists(context: PlanningContext, mode: int, settings: LabelSettings) -> bool:
    """``ContactSequenceExists`` of Alg. 4: PFS (composed through the registry) reaches the goal."""
    registry: Any = context.strategies
    components: dict[str, Any] = {}
    for group, name in settings.strategies:
        strategy = registry.build(group, {"name": name}, context)
        components[group] = [strategy] if group in ("feasibility", "edge_cost") else strategy
    inner = registry.build("transition", {"name": "contact_projection", "palms": bool(MODE_HANDS[mode]),
                                          "step_height_max": settings.step_height_max}, context)
    components["transition"] = ModeTransitions(inner, MODE_HANDS[mode], settings.palm_limit)
    planner = registry.get("planner", "pfs").cls(registry.make_config("planner", {"name": "pfs"}), context,
                                                 **components)
    outcome = planner.plan(SearchLimits(time_limit=settings.time_limit, max_expansions=settings.max_expansions))
    return outcome.status == "success"
