"""``planner=segmented``: the Ch. V framework (§5.6–5.9, Alg. 6) — guiding path, segments, PFS or RA per segment.

1. The guiding torso path (§5.4, Eqs. 5.3–5.4) is planned with the
   ``traversability`` model from the start stance's torso pose to the goal.
2. The ``segmenter`` (``eq59``: mode cuts, then Eq. 5.9) cuts it into
   segments, each with a contact mode, a method (PFS or RA) and a goal region
   (r_g about its last torso cell; the last segment ends in the environment's
   goal region).
3. The segments are planned in Alg. 6's order by the per-segment planners
   named in ``pfs_planner`` and ``ra_planner`` (registry names; each built
   through :attr:`PlanningContext.strategies` for the segment's own problem:
   the previous segment's last stance as start, the segment's goal region, the
   mode's palms only). An RA segment is planned *before* the PFS segment
   leading to it, from a stance at its first torso cell, so that PFS aims at
   RA's first stance (the goal region about its feet); the clamber RA replaces
   its plan's first stance by the start it is given, so RA is then adapted
   again from the stance PFS reached, which joins the two exactly. Two
   adjacent RA segments are bridged by a PFS allowing every palm (§5.9); an RA
   failure falls back to PFS. Without a registered ``ra`` (no plan library
   plugin) or with ``ra_planner: null`` every segment is PFS ("Segmentation +
   PFS" of Table 5.1).

The result is one continuous plan, the concatenation of the segments'; the
plan document's ``guiding_path`` block (docs/formats.md, "Extension: guiding
path") records the path, the segments and a heat map of the predicted
traversability. All planners share the command's clock: each segment gets
what is left of ``time_limit``. :mod:`.segment_run` runs the segments in
Alg. 6's order; :mod:`.segment_document` writes the block.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

import numpy as np

from clamber.errors import InputError
from clamber.interfaces import (
    EdgeCost,
    FeasibilityChecker,
    Heuristic,
    PlanOutcome,
    Planner,
    PlanningContext,
    SearchAlgorithm,
    SearchLimits,
    StrategyConfig,
    TransitionModel,
)
from clamber.interfaces.options import option
from clamber.interfaces.segmenter import GuidingPath, Segment, Segmenter
from clamber.interfaces.traversability_model import TraversabilityModel
from clamber.model.types import HANDS, ActionType, Goal, Stance, State, Transition
from clamber.registry import LIST_GROUPS
from clamber_traversability.guiding_path import GuidingPathPlanner, GuidingPathSettings, GuidingPathStopped
from clamber_traversability.labels import MODE_HANDS, feasible_combinations
from clamber_traversability.segment_document import guiding_path_document, heat_map
from clamber_traversability.segment_run import ALL_MODES, SegmentRun


@dataclass
class SegmentedConfig(StrategyConfig):
    """Options of ``planner=segmented``.

    Attributes
    ----------
    pfs_planner, ra_planner
        The per-segment planners: a registry name (``name``) with that planner's options; a key
        naming one of its components (``plan_library: {name: sqlite, path: lib.sqlite}``) configures
        that component, the others (search, transition, feasibility, edge costs, heuristic) are this
        run's, rebuilt for each segment. ``ra_planner: null``: every segment PFS. RA runs without a motion
        generator by default (``motion: ""``): CES on every candidate costs seconds each here, more than a
        segment's budget; ``planner.ra_planner.motion=ces`` restores it.
    ra_share
        Each RA call (look-ahead or adaptation) gets at most this share of the time left, so that a
        slow RA leaves PFS time to fall back.
    first_solution
        Each segment's search stops at its first plan (the search's ``stop_at_first`` where it has one,
        ANA*): an anytime search would spend the whole budget on the first segment.
    palm_limit
        n_p,lim: at most this many palm candidates per PFS expansion (null: all).
    w_s, w_m, w_tr, resolution, angle_deg, guiding_search
        The guiding path's Eq. 5.3–5.4 weights, torso grid and search (:class:`GuidingPathSettings`).
    """

    name: str = "segmented"
    pfs_planner: dict[str, Any] = field(default_factory=lambda: {"name": "pfs"})
    ra_planner: Optional[dict[str, Any]] = field(default_factory=lambda: {"name": "ra", "motion": ""})
    ra_share: float = option(0.5, gt=0, le=1)
    first_solution: bool = True
    palm_limit: Optional[int] = option(None, ge=1)
    w_s: float = option(3.0, ge=0)
    w_m: float = option(2.0, ge=0)
    w_tr: float = option(10.0, ge=0)
    resolution: float = option(0.15, gt=0)
    angle_deg: float = option(30.0, gt=0, le=180)
    guiding_search: str = option("astar", choices=("astar", "dijkstra"))


class ModeContacts(TransitionModel):
    """Another transition model's candidates restricted to a mode: every foot step, the mode's palms, and the
    break of any palm (a palm of the previous segment's mode may always be lifted); at most ``palm_limit``
    palm candidates per expansion. From the segment's start state (the one state without ``last_moved``)
    the end effector the previous segment moved last does not move (Ch. III §3.2 across the join)."""

    def __init__(self, inner: TransitionModel, hands: tuple[str, ...], palm_limit: int | None,
                 blocked: str | None = None) -> None:
        super().__init__(inner.config, inner.context)
        self.inner, self.hands, self.palm_limit, self.blocked = inner, hands, palm_limit, blocked

    def stride_max(self) -> float | None:
        """The inner model's bound: dropping candidates never lengthens a stride."""
        return self.inner.stride_max()

    def candidates(self, state: State) -> list[Transition]:
        out, palms = [], 0
        blocked = self.blocked if state.last_moved is None else None
        for t in self.inner.candidates(state):
            hand = t.action.end_effector
            if hand == blocked:
                continue
            if hand not in HANDS or t.action.type is ActionType.BREAK:
                out.append(t)
            elif hand in self.hands and (self.palm_limit is None or palms < self.palm_limit):
                out.append(t)
                palms += 1
        return out


def strategy_node(strategy: Any) -> dict[str, Any]:
    """The config node that builds ``strategy`` again (its ``Config`` as a mapping)."""
    return dataclasses.asdict(strategy.config)


def segmented_defaults() -> dict[str, str]:
    """``component_defaults`` of :class:`Segmented`: the traversability model ``svr`` where its trained
    regressors ship with the plugin (:data:`clamber_traversability.svr_model.SHIPPED`), else the untrained
    ``features``; the segmenter ``eq59``."""
    from clamber_traversability.svr_model import SHIPPED

    return {"traversability": "svr" if (SHIPPED / "regressors.npz").is_file() else "features", "segmenter": "eq59"}


class Segmented(Planner):
    """``planner=segmented``: guiding path, Eq. 5.9 segments, PFS / RA per segment in Alg. 6's order (§5.6–5.9)."""

    Config = SegmentedConfig
    components = ("search", "transition", "feasibility", "edge_cost", "heuristic", "traversability", "segmenter")
    component_defaults = segmented_defaults()

    def __init__(self, config: SegmentedConfig, context: PlanningContext, *, search: SearchAlgorithm,
                 transition: TransitionModel, feasibility: Sequence[FeasibilityChecker],
                 edge_cost: Sequence[EdgeCost], heuristic: Heuristic, traversability: TraversabilityModel,
                 segmenter: Segmenter) -> None:
        super().__init__(config, context)
        if context.strategies is None:
            raise ValueError("planner=segmented builds its segment planners through the registry "
                             "(PlanningContext(strategies=...))")
        self.registry: Any = context.strategies
        self.model, self.segmenter = traversability, segmenter
        search_node = strategy_node(search)
        if config.first_solution and "stop_at_first" in search_node:
            search_node["stop_at_first"] = True
        self.shared: dict[str, Any] = {"search": search_node, "transition": strategy_node(transition),
                                       "heuristic": strategy_node(heuristic),
                                       "feasibility": {c.config.name: strategy_node(c) for c in feasibility},
                                       "edge_cost": {c.config.name: strategy_node(c) for c in edge_cost}}
        self.pfs_node = self._planner_node("planner.pfs_planner", config.pfs_planner)
        self.ra_node, self.ra_note = None, "ra_planner: null"
        if config.ra_planner is not None:
            name = config.ra_planner.get("name")
            if name == "ra" and "ra" not in self.registry.names("planner"):
                self.ra_note = "planner 'ra' is not installed (the plan library plugin): Segmentation + PFS"
            else:
                self.ra_node, self.ra_note = self._planner_node("planner.ra_planner", config.ra_planner), None

    def _planner_node(self, key: str, node: dict[str, Any]) -> tuple[type, Any, dict[str, Any]]:
        """A per-segment planner's class, checked config and component nodes (checked before planning)."""
        if not isinstance(node, dict) or not isinstance(node.get("name"), str):
            raise InputError(f"{key} must be a mapping with a planner 'name', got {node!r}")
        if node["name"] not in self.registry.names("planner"):
            raise InputError(f"{key}.name: unknown planner {node['name']!r}; available: "
                             f"{self.registry.names('planner')}")
        cls = self.registry.get("planner", node["name"]).cls
        groups = tuple(getattr(cls, "components", ()))
        options = {k: v for k, v in node.items() if k not in groups}
        try:
            config = self.registry.make_config("planner", options)
            nodes = self._component_nodes(key, cls, node, groups)
        except InputError as exc:
            raise InputError(str(exc), key) from None
        return cls, config, nodes

    def _component_nodes(self, key: str, cls: type, node: dict[str, Any],
                         groups: tuple[str, ...]) -> dict[str, Any]:
        """The config nodes of a per-segment planner's components (its node's, else this run's, else its
        defaults), each checked."""
        nodes: dict[str, Any] = {}
        for group in groups:
            given = node.get(group)
            if given is None and group in self.shared:
                given = self.shared[group]
            if given is None:
                default = getattr(cls, "component_defaults", {}).get(group)
                if default is None:
                    raise InputError(f"{key}.{group} is required by planner {node['name']!r}")
                given = {"name": default}
            if group in LIST_GROUPS:
                subs = given.values() if isinstance(given, dict) and "name" not in given else \
                    (given if isinstance(given, list) else [given])
                for sub in subs:
                    self.registry.make_config(group, sub)
                nodes[group] = list(subs)
            else:
                self.registry.make_config(group, given)
                nodes[group] = given
        return nodes

    def _segment_planner(self, which: tuple[type, Any, dict[str, Any]], context: PlanningContext,
                         hands: tuple[str, ...], blocked: str | None) -> Planner:
        """The planner ``which`` built for one segment's problem, its transition model restricted to ``hands``."""
        cls, config, nodes = which
        components: dict[str, Any] = {}
        for group, node in nodes.items():
            if group in LIST_GROUPS:
                components[group] = [self.registry.build(group, sub, context) for sub in node]
            else:
                components[group] = self.registry.build(group, node, context)
        if "transition" in components:
            components["transition"] = ModeContacts(components["transition"], hands,
                                                    self.config.palm_limit, blocked)  # type: ignore[attr-defined]
        return cls(config, context, **components)

    def run_planner(self, which: tuple[type, Any, dict[str, Any]], start: Stance, goal: Goal, mode: int,
             limits: SearchLimits, blocked: str | None = None) -> PlanOutcome:
        """One segment planner from ``start`` to ``goal`` with ``mode``'s palms, on the shared clock; ``blocked``
        is the end effector that moved into ``start`` (it does not move first)."""
        environment = dataclasses.replace(self.context.environment, start=start, goal=goal)
        context = PlanningContext(environment, self.context.robot, self.context.seed,
                                  self.context.friction_edges, strategies=self.registry)
        return self._segment_planner(which, context, MODE_HANDS[mode], blocked).plan(limits)

    def guiding_path(self, deadline: float | None = None) -> tuple[GuidingPathPlanner, GuidingPath | None]:
        """The Eq. 5.3-optimal torso path from the start stance's torso pose to the goal (§5.4); raises
        :class:`GuidingPathStopped` when ``deadline`` passes between its stages or its features' chunks."""
        config: SegmentedConfig = self.config  # type: ignore[assignment]
        environment = self.context.environment
        settings = GuidingPathSettings(w_s=config.w_s, w_m=config.w_m, w_tr=config.w_tr,
                                       resolution=config.resolution, angle_deg=config.angle_deg,
                                       search=config.guiding_search)
        planner = GuidingPathPlanner(environment, self.model, settings, deadline=deadline)
        start = environment.start
        middle = start.feet_midpoint
        return planner, planner.plan((float(middle[0]), float(middle[1]), float(start.heading)),
                                     (float(environment.goal.position[0]), float(environment.goal.position[1])))

    def aim_stance(self, pose: np.ndarray) -> Stance | None:
        """A stance at a torso cell for RA's look-ahead: the Eq. 5.5 pair nearest the start stance's feet
        placed about the cell (None where no pair has both feet on a surface)."""
        stances = feasible_combinations(self.context, pose)
        if not stances:
            return None
        start = self.context.environment.start
        half = 0.5 * np.linalg.norm(start["left_foot"].position[:2] - start["right_foot"].position[:2])
        c, s = math.cos(pose[2]), math.sin(pose[2])
        left = np.array([pose[0] - s * half, pose[1] + c * half])
        right = np.array([pose[0] + s * half, pose[1] - c * half])
        return min(stances, key=lambda st: float(np.linalg.norm(st["left_foot"].position[:2] - left)
                                                 + np.linalg.norm(st["right_foot"].position[:2] - right)))

    def plan(self, limits: SearchLimits) -> PlanOutcome:
        started = limits.started if limits.started is not None else time.monotonic()
        limits = dataclasses.replace(limits, started=started, on_solution=None)
        environment = self.context.environment
        try:
            grid, path = self.guiding_path(started + limits.time_limit)
        except GuidingPathStopped as stop:   # past the deadline in the features or between the stages
            elapsed = time.monotonic() - started
            status = "timeout" if limits.stop.is_set() else "no_plan"
            return PlanOutcome(status, f"time limit of {limits.time_limit:g} s reached before any segment was "
                               f"planned ({stop})", [environment.start], [], [],
                               {"planning_time_s": elapsed, "guiding_path_s": elapsed, "segment_count": 0,
                                "guiding_path": "stopped", "traversability": self.model.config.name})
        guiding_s = time.monotonic() - started
        run = SegmentRun(self, limits, started, None if path is None else path.poses)
        if path is None:
            run.pfs(-1, 0, 0, ALL_MODES, "pfs", "pfs_fallback", environment.goal)
            segments: list[Segment] = []
        else:
            segments = self.segmenter.segment(path)
            run.plan_segments(segments, environment.goal)
        outcome = run.outcome()
        outcome.stats.update(guiding_path_s=guiding_s, ra=self.ra_note or "available",
                             traversability=self.model.config.name, segmenter=self.segmenter.config.name,
                             planned_order=run.order, guiding_path="found" if path is not None else
                             "none to the goal: the whole problem planned by PFS with every palm")
        outcome.extra["guiding_path"] = guiding_path_document(path, run.records, heat_map(grid))
        return outcome


__all__ = ["ModeContacts", "Segmented", "SegmentedConfig", "segmented_defaults"]
