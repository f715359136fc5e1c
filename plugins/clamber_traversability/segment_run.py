"""One run of ``planner=segmented`` (:mod:`.segmented`): the segments planned in Alg. 6's order and joined.

:class:`SegmentRun` holds the plan so far (stances, steps), each segment's
:class:`~clamber_traversability.segment_document.SegmentRecord` and the order in
which the per-segment planners ran; :func:`exploration_order` is Alg. 6 itself.
"""
from __future__ import annotations

import dataclasses
import time
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from clamber.interfaces import PlanOutcome, PlanStep, SearchLimits
from clamber.interfaces.segmenter import CONTACT_MODES, Segment
from clamber.model.types import HANDS, ActionType, Goal, Stance
from clamber_traversability.labels import MODE_HANDS
from clamber_traversability.segment_document import SegmentRecord

if TYPE_CHECKING:
    from clamber_traversability.segmented import Segmented

#: the mode of every palm (CONTACT_MODES index): PFS bridges between RA segments and the no-path fallback use it
ALL_MODES = CONTACT_MODES.index("all")


def exploration_order(methods: Sequence[str]) -> list[int]:
    """Alg. 6: the segment indices in planning order — each RA segment before the PFS run leading to it."""
    order: list[int] = []
    waiting: list[int] = []
    for k, method in enumerate(methods):
        if method == "pfs":
            waiting.append(k)
        else:
            order += [k, *waiting]
            waiting = []
    return order + waiting


class SegmentRun:
    """One segmented planning run: the stances so far, the segments' records, Alg. 6's order as executed."""

    def __init__(self, planner: Segmented, limits: SearchLimits, started: float,
                 poses: np.ndarray | None) -> None:
        self.planner, self.limits, self.started, self.poses = planner, limits, started, poses
        self.stances: list[Stance] = [planner.context.environment.start]
        self.steps: list[PlanStep] = []
        self.records: list[SegmentRecord] = []
        self.order: list[str] = []
        self.failed: PlanOutcome | None = None
        self.stats: dict[str, Any] = {"segments": [], "expansions": 0}

    @property
    def last_moved(self) -> str | None:
        """The end effector of the plan's last transition so far."""
        return self.steps[-1].transition.action.end_effector if self.steps else None

    def ra_limits(self) -> SearchLimits:
        """The limits of one RA call: at most ``ra_share`` of the time left, from now."""
        now = time.monotonic()
        left = max(self.limits.time_limit - (now - self.started), 0.0)
        share = self.planner.config.ra_share  # type: ignore[attr-defined]
        return dataclasses.replace(self.limits, started=now, time_limit=max(share * left, 1e-3))

    def expired(self) -> bool:
        return self.limits.stop.is_set() or time.monotonic() - self.started >= self.limits.time_limit

    def _record(self, k: int, start: int, end: int, mode: int, method: str, planned_by: str,
                outcome: PlanOutcome) -> bool:
        """Append a segment planner's outcome (joining its stances and steps on success); False on failure."""
        first = len(self.stances) - 1
        if outcome.status == "success":
            self.stances += outcome.stances[1:]
            self.steps += outcome.steps
        else:
            self.failed = outcome
        self.records.append(SegmentRecord(start, end, mode, method, planned_by, first, len(self.stances) - 1,
                                          outcome.status))
        self.stats["segments"].append({"segment": k, "planned_by": planned_by, "status": outcome.status,
                                       "message": outcome.message,
                                       "planning_time_s": outcome.stats.get("planning_time_s"),
                                       "expansions": outcome.stats.get("expansions")})
        self.stats["expansions"] += int(outcome.stats.get("expansions") or 0)
        return outcome.status == "success"

    def pfs(self, k: int, start: int, end: int, mode: int, method: str, planned_by: str, goal: Goal) -> bool:
        """Plan one segment (or bridge) with the PFS planner from the last stance so far."""
        self.order.append(f"{planned_by}:{k}")
        if self.expired():   # building a segment's PFS can take seconds (a grid heuristic): not past the limit
            outcome = PlanOutcome("timeout" if self.limits.stop.is_set() else "no_plan",
                                  "not started: the run's time was up", [self.stances[-1]], [], [])
        else:
            outcome = self.planner.run_planner(self.planner.pfs_node, self.stances[-1], goal, mode, self.limits,
                                               self.last_moved)
        return self._record(k, start, end, mode, method, planned_by, outcome)

    def run_ra(self, start: Stance, goal: Goal, mode: int, blocked: str | None) -> PlanOutcome:
        """The RA planner from ``start``; a plan that moves ``blocked`` first (§3.2 across the join) or places a
        palm outside ``mode`` (the text's libraries are per mode; this one is not) is refused (``no_plan``)."""
        outcome = self.planner.run_planner(self.planner.ra_node, start, goal, mode, self.ra_limits(), blocked)
        if outcome.status != "success":
            return outcome
        actions = [step.transition.action for step in outcome.steps]
        if actions and blocked is not None and actions[0].end_effector == blocked:
            return dataclasses.replace(outcome, status="no_plan",
                                       message=f"RA's plan moves {blocked} first, which the plan moved last (§3.2)")
        outside = [a.end_effector for a in actions if a.end_effector in HANDS and a.type is not ActionType.BREAK
                   and a.end_effector not in MODE_HANDS[mode]]
        if outside:
            return dataclasses.replace(outcome, status="no_plan", message=(
                f"RA's plan places {outside[0]}, outside the segment's mode {CONTACT_MODES[mode]}"))
        return outcome

    def ra(self, k: int, segment: Segment, goal: Goal) -> bool:
        """Plan one RA segment from the last stance so far; on failure, PFS from there (Alg. 6 fallback)."""
        self.order.append(f"ra:{k}")
        outcome = self.run_ra(self.stances[-1], goal, segment.mode, self.last_moved)
        if outcome.status == "success":
            return self._record(k, segment.start, segment.end, segment.mode, "ra", "ra", outcome)
        if self.expired():
            return self._record(k, segment.start, segment.end, segment.mode, "ra", "ra", outcome)
        self.stats.setdefault("ra_failures", []).append({"segment": k, "status": outcome.status,
                                                         "message": outcome.message})
        return self.pfs(k, segment.start, segment.end, segment.mode, "ra", "pfs_fallback", goal)

    def look_ahead(self, k: int, segment: Segment, goal: Goal) -> Goal | None:
        """Alg. 6: RA for segment ``k`` from a stance at its first torso cell, before the PFS leading to it;
        the goal region about RA's first stance for that PFS (r_g of the segmenter), or None if RA failed."""
        pose = self.poses[segment.start]
        stance = self.planner.aim_stance(pose)
        self.order.append(f"ra_look_ahead:{k}")
        if stance is None:
            return None
        outcome = self.run_ra(stance, goal, segment.mode, None)
        self.stats.setdefault("ra_look_ahead", []).append({"segment": k, "status": outcome.status,
                                                           "message": outcome.message})
        if outcome.status != "success":
            return None
        return Goal(np.asarray(outcome.stances[0].feet_midpoint, dtype=float), float(segment.goal.radius))

    def plan_segments(self, segments: list[Segment], final: Goal) -> None:
        """Every segment in Alg. 6's order, joined into one plan; stops at the first failure.

        From segment ``k`` (the next to plan from the last stance so far), ``later`` is the first RA segment
        at or after it: RA looks ahead at ``later`` (before the PFS run ``k … later − 1``, or before the
        bridge when ``later`` follows an RA plan), the PFS run is planned in order with its last segment
        aiming at RA's first stance, then RA is adapted from the stance reached (PFS on failure).
        """
        goals = [s.goal for s in segments[:-1]] + [final]
        methods = [s.method if self.planner.ra_node is not None else "pfs" for s in segments]
        self.stats["alg6_order"] = exploration_order(methods)
        k = 0
        while k < len(segments):
            later = next((r for r in range(k, len(segments)) if methods[r] == "ra"), len(segments))
            after_ra = bool(self.records) and self.records[-1].planned_by == "ra"
            aim = None
            if later < len(segments) and (later > k or after_ra):
                aim = self.look_ahead(later, segments[later], goals[later])
                if aim is None:
                    methods[later] = "fallback"
            for j in range(k, later):
                s = segments[j]
                if not self.pfs(j, s.start, s.end, s.mode, s.method, "pfs" if s.method == "pfs" else
                                "pfs_fallback", aim if (j == later - 1 and aim is not None) else goals[j]):
                    return
            if later == len(segments):
                return
            s = segments[later]
            if methods[later] == "fallback":
                if not self.pfs(later, s.start, s.end, s.mode, s.method, "pfs_fallback", goals[later]):
                    return
            else:
                if later == k and aim is not None and not self.pfs(later, s.start, s.start, ALL_MODES, "pfs",
                                                                    "pfs_bridge", aim):
                    return
                if not self.ra(later, s, goals[later]):
                    return
            k = later + 1

    def outcome(self) -> PlanOutcome:
        """The joined plan: success when every segment succeeded, else the stances so far."""
        elapsed = time.monotonic() - self.started
        self.stats.update(planning_time_s=elapsed, segment_count=len(self.records),
                          pfs_segments=sum(r.planned_by != "ra" for r in self.records),
                          ra_segments=sum(r.planned_by == "ra" for r in self.records))
        if self.failed is None:
            cost = float(sum(sum(step.cost_terms.values()) for step in self.steps))
            return PlanOutcome("success", f"{len(self.records)} segments joined", self.stances, self.steps,
                               [{"time_s": elapsed, "cost": cost}], self.stats)
        last = self.records[-1]
        # as PFS reports it: ``timeout`` for an interrupted run, ``no_plan`` (with the reason) for the time limit
        # (RA says ``timeout`` at its own time limit too: the run's stop event alone means an interrupt)
        status = "timeout" if self.limits.stop.is_set() else "no_plan"
        reason = "interrupted" if self.limits.stop.is_set() else \
            f"time limit of {self.limits.time_limit:g} s reached" if self.expired() else self.failed.message
        return PlanOutcome(status, f"segment {len(self.records)} ({last.planned_by}, guiding path poses "
                           f"{last.start}-{last.end}) failed: {reason}; the stances of the segments before it",
                           self.stances, self.steps, [], self.stats)


__all__ = ["ALL_MODES", "SegmentRun", "exploration_order"]
