"""The Ch. IV framework (§4.3, Fig. 4.1): PFS and RA in parallel processes; the first valid plan wins.

``planner=pfs_ra`` runs RA (:class:`~clamber_library.planner.RetrieveAndAdapt`) in a child process
forked from the planner (the ``fork`` start method: the strategies built by the composition are
inherited, nothing is pickled but the child's outcome) while PFS plans in the calling process.
Both honour the command's time limit; an interrupt (Ctrl-C: the CLI sets ``limits.stop``) stops
PFS, which returns its best plan so far as it does alone, and the child is terminated and joined —
no process outlives :meth:`PfsRa.plan`. The child ignores SIGINT itself (the parent decides) and
stops when its parent dies.

A plan is *valid* when it passed the same checks on both sides: the feasibility pipeline (PFS's
search, RA's replay) and then the motion generator ``planner.motion`` (the seed's CES; §4.3: a PFS
contact plan that fails the whole-body optimisation is an *optimisation failure*, Fig. 4.6). PFS's
plan goes through the same generator as RA's (the one RA's planner built through the registry), in a
second forked process, on the command's deadline, so that an RA plan arriving meanwhile or an
interrupt ends it at once. With a motion generator PFS stops at its first solution (an anytime search
would otherwise return at the deadline, leaving no time for the motion). A PFS plan that fails its
motion loses: the race waits for RA; a motion process that dies without a verdict makes the race an
``error`` unless RA wins.

A valid PFS plan is *novel* when it is at least d_min from every stored plan (Alg. 2): it is added
to the library (the library grows with use) — unless the library is the read-only one shipped in
the package, which is never written (give ``plan_library.path=`` a library of your own to grow). A
plan that failed its motion, or whose motion an interrupt stopped, is never added.
"""
from __future__ import annotations

import math
import multiprocessing
import os
import signal
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Any, Sequence

from clamber.interfaces import (
    TIME_LIMIT,
    EdgeCost,
    FeasibilityChecker,
    Heuristic,
    JointTrajectory,
    MotionGenerator,
    PlanOutcome,
    Planner,
    PlanningContext,
    SearchAlgorithm,
    SearchLimits,
    StrategyConfig,
    TransitionModel,
)
from clamber.interfaces.options import option
from clamber.interfaces.plan_library import LibraryPlan, PlanLibrary
from clamber.model.types import Action, Stance

from clamber.builtin.pfs import Pfs, PfsConfig
from clamber_library.planner import ADAPTATIONS, RaConfig, RetrieveAndAdapt

#: seconds the parent waits for the child after asking it to stop, before killing it
JOIN_GRACE_S = 2.0
#: how often (s) the parent's watcher looks at the child's pipe and the interrupt
POLL_S = 0.02


@dataclass
class PfsRaConfig(StrategyConfig):
    """Options of ``planner=pfs_ra``.

    Attributes
    ----------
    motion
        The motion generator every plan must pass, RA's candidates and PFS's plan alike (``ces``;
        ``""`` for none), as :attr:`~clamber_library.planner.RaConfig.motion`.
    adaptations, repair_radius, deepening, deepening_radius
        RA's adaptations, repair radius and anytime deepening, as
        :class:`~clamber_library.planner.RaConfig`.
    grow
        Add a novel PFS plan to the library (Alg. 2). The shipped library is never written.
    """

    name: str = "pfs_ra"
    motion: str = "ces"
    adaptations: list[str] = field(default_factory=lambda: list(ADAPTATIONS))
    repair_radius: float = option(0.15, ge=0)
    deepening: int = option(3, ge=0)
    deepening_radius: float = option(0.05, ge=0)
    grow: bool = True


def _exit_with_parent(parent: int, stop: threading.Event | None = None) -> None:
    """Watch the parent: when it dies, set ``stop`` (the child stops at its next check) or exit at once."""
    while os.getppid() == parent:
        time.sleep(0.2)
    if stop is None:
        os._exit(1)
    stop.set()


def _ra_child(connection: Any, ra: RetrieveAndAdapt, limits: SearchLimits, parent: int) -> None:
    """The child: RA within the same clock, its outcome sent back; stops when the parent dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    stop = threading.Event()
    threading.Thread(target=_exit_with_parent, args=(parent, stop), daemon=True).start()
    outcome = ra.plan(replace(limits, stop=stop, on_progress=None, on_solution=None))
    connection.send(outcome)
    connection.close()


def motion_verdict(trajectory: JointTrajectory, time_s: float) -> dict[str, Any]:
    """The ``stats.race.pfs_motion`` block of a generated trajectory.

    ``status``: ``ok``; ``failed`` — the generator's verdict that the sequence cannot be followed
    (Fig. 4.6's optimisation failure); ``stopped`` — no verdict (reason ``time_limit``: the
    generator reached the deadline).
    """
    status = trajectory.status
    if status != "ok" and trajectory.reason == TIME_LIMIT:
        status = "stopped"
    return {"status": status, "reason": trajectory.reason, "message": trajectory.message,
            "failed_transition": trajectory.failed_transition, "frames": len(trajectory.q), "time_s": time_s}


def _motion_child(connection: Any, generator: MotionGenerator, stances: list[Stance], actions: list[Action],
                  deadline: float, parent: int) -> None:
    """The motion process: PFS's plan through the motion generator, its :func:`motion_verdict` sent back."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()
    began = time.monotonic()
    trajectory = generator.generate(stances, actions, deadline=deadline)
    connection.send(motion_verdict(trajectory, time.monotonic() - began))
    connection.close()


def _stopped(reason: str) -> dict[str, Any]:
    """A motion block without a verdict: not run, or ended by the parent (``interrupted``, ``ra_first``,
    ``time_limit``)."""
    return {"status": "stopped", "reason": reason, "message": "", "failed_transition": None, "frames": 0}


class _RaChild:
    """RA's process and the read end of its pipe; its outcome (``None``: it died without one) once read."""

    def __init__(self, process: Any, receiver: Any) -> None:
        self.process, self.receiver = process, receiver
        self.received = False
        self.outcome: PlanOutcome | None = None
        self.at = math.inf

    def poll(self, timeout: float) -> bool:
        """Read RA's outcome if it comes within ``timeout`` s; whether it has been read."""
        if not self.received and self.receiver.poll(timeout):
            try:
                self.outcome = self.receiver.recv()
            except EOFError:   # the child died without an outcome
                self.outcome = None
            self.received, self.at = True, time.monotonic()
        return self.received

    @property
    def succeeded(self) -> bool:
        return self.outcome is not None and self.outcome.status == "success"

    def wait(self, stop: threading.Event, deadline: float) -> None:
        """Until RA's outcome is read (or the child is gone), ``stop`` is set, or :data:`JOIN_GRACE_S` past
        ``deadline`` (RA stops there by itself)."""
        while not self.poll(POLL_S) and self.process.is_alive() and not stop.is_set() \
                and time.monotonic() < deadline + JOIN_GRACE_S:
            pass
        self.poll(0)


class PfsRa(Planner):
    """``planner=pfs_ra``: PFS ∥ RA (§4.3); the first valid plan wins, a novel PFS plan joins the library."""

    Config = PfsRaConfig
    components = ("search", "transition", "feasibility", "edge_cost", "heuristic", "plan_library")
    component_defaults = {"plan_library": "sqlite"}

    def __init__(self, config: PfsRaConfig, context: PlanningContext, *, search: SearchAlgorithm,
                 transition: TransitionModel, feasibility: Sequence[FeasibilityChecker],
                 edge_cost: Sequence[EdgeCost], heuristic: Heuristic, plan_library: PlanLibrary) -> None:
        super().__init__(config, context)
        self.library = plan_library
        self.pfs = Pfs(PfsConfig(), context, search=search, transition=transition, feasibility=feasibility,
                       edge_cost=edge_cost, heuristic=heuristic)
        ra_config = RaConfig(motion=config.motion, adaptations=list(config.adaptations),
                             repair_radius=config.repair_radius, deepening=config.deepening,
                             deepening_radius=config.deepening_radius)
        self.ra = RetrieveAndAdapt(ra_config, context, plan_library=plan_library, transition=transition,
                                   feasibility=feasibility, edge_cost=edge_cost)
        self.motion: MotionGenerator | None = self.ra.pipeline.motion   # the one RA built through the registry

    def plan(self, limits: SearchLimits) -> PlanOutcome:
        started = limits.started if limits.started is not None else time.monotonic()
        limits = replace(limits, started=started)
        deadline = started + limits.time_limit
        fork = multiprocessing.get_context("fork")
        receiver, sender = fork.Pipe(duplex=False)
        process = fork.Process(target=_ra_child, args=(sender, self.ra, limits, os.getpid()), daemon=True,
                               name="clamber-ra")
        process.start()
        sender.close()
        ra = _RaChild(process, receiver)
        pfs_stop = threading.Event()

        def watch() -> None:
            """Forward an interrupt to PFS; stop PFS as soon as RA's valid plan arrives."""
            while not pfs_stop.is_set():
                if limits.stop.is_set() or (ra.poll(POLL_S) and ra.succeeded):
                    pfs_stop.set()
                elif ra.received:
                    pfs_stop.wait(POLL_S)

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        motion: dict[str, Any] | None = None
        try:
            pfs = self.pfs.plan(self._pfs_limits(limits, pfs_stop))
            pfs_at = searched_at = time.monotonic()
            pfs_stop.set()
            watcher.join()   # one thread from here on: the motion process is forked from it
            if pfs.status == "success" and self.motion is not None:
                if limits.stop.is_set():
                    motion = _stopped("interrupted")
                elif ra.succeeded:
                    motion = _stopped("ra_first")
                else:
                    motion = self._pfs_motion(pfs, deadline, ra, limits.stop)
                motion["at_s"] = time.monotonic() - started
                pfs_at = time.monotonic()   # PFS's plan is ready when its motion is
            if not self._ready(pfs, motion) and not limits.stop.is_set():
                ra.wait(limits.stop, deadline)   # PFS gave up, or its plan failed its motion: RA keeps its own clock
        finally:
            pfs_stop.set()
            watcher.join()
            ra.poll(0)
            self._end(process)
            receiver.close()
        return self._winner(pfs, searched_at, pfs_at, motion, ra.outcome, ra.at, started, process.pid)

    def _pfs_limits(self, limits: SearchLimits, pfs_stop: threading.Event) -> SearchLimits:
        """PFS's limits in the race: stopped by ``pfs_stop``; with a motion generator, at its first solution —
        an anytime search would otherwise return at the deadline, leaving its plan no time for the motion."""
        if self.motion is None:
            return replace(limits, stop=pfs_stop)
        reported = limits.on_solution

        def first_solution(solution: Any) -> None:
            if reported is not None:
                reported(solution)
            pfs_stop.set()

        return replace(limits, stop=pfs_stop, on_solution=first_solution)

    def _pfs_motion(self, pfs: PlanOutcome, deadline: float, ra: _RaChild, stop: threading.Event) -> dict[str, Any]:
        """PFS's plan through the motion generator in a forked process: its :func:`motion_verdict`, or a
        :func:`_stopped` block when an interrupt, RA's valid plan or the deadline (with
        :data:`JOIN_GRACE_S` for the generator to stop by itself) came first."""
        fork = multiprocessing.get_context("fork")
        receiver, sender = fork.Pipe(duplex=False)
        actions = [step.transition.action for step in pfs.steps]
        process = fork.Process(target=_motion_child, name="clamber-pfs-motion", daemon=True,
                               args=(sender, self.motion, list(pfs.stances), actions, deadline, os.getpid()))
        process.start()
        sender.close()
        verdict: dict[str, Any] | None = None
        try:
            while verdict is None:
                if receiver.poll(POLL_S):
                    try:
                        verdict = receiver.recv()
                    except EOFError:   # the process died without a verdict
                        verdict = {**_stopped("died"), "status": "error",
                                   "message": f"the motion process ended with exit code {process.exitcode}"}
                elif stop.is_set():
                    verdict = _stopped("interrupted")
                elif ra.poll(0) and ra.succeeded:
                    verdict = _stopped("ra_first")
                elif time.monotonic() > deadline + JOIN_GRACE_S:
                    verdict = _stopped(TIME_LIMIT)
        finally:
            self._end(process)
            receiver.close()
        return {"generator": self.config.motion, **verdict}  # type: ignore[attr-defined]

    @staticmethod
    def _ready(pfs: PlanOutcome, motion: dict[str, Any] | None) -> bool:
        """Whether PFS's outcome is a plan to return: a success whose motion passed (or none is configured),
        or the best plan so far of an interrupted run (returned as PFS alone returns it)."""
        if pfs.status != "success" or motion is None:
            return pfs.status == "success"
        return motion["status"] == "ok" or (motion["status"] == "stopped" and motion["reason"] == "interrupted")

    @staticmethod
    def _end(child: Any) -> None:
        """Terminate and join the child (kill it after :data:`JOIN_GRACE_S`): no orphan is left."""
        if child.is_alive():
            child.terminate()
            child.join(JOIN_GRACE_S)
        if child.is_alive():
            child.kill()
        child.join()

    def _winner(self, pfs: PlanOutcome, searched_at: float, pfs_at: float, motion: dict[str, Any] | None,
                ra: PlanOutcome | None, ra_at: float, started: float, ra_pid: int) -> PlanOutcome:
        """The valid plan that was ready first (RA's or PFS's); a novel, checked PFS plan grows the library.

        With neither: PFS's outcome when it found no plan (its status); when its plan failed its motion, an
        optimisation failure — ``no_plan``, or ``timeout`` when a side was stopped without a verdict.
        ``searched_at``: when PFS's search ended; ``pfs_at``: when its plan was ready (its motion's end).
        """
        race = {"pfs_status": pfs.status, "pfs_end_reason": pfs.stats.get("end_reason"),
                "pfs_time_s": searched_at - started, "pfs_motion": motion,
                "ra_status": None if ra is None else ra.status,
                "ra_time_s": None if ra is None else ra_at - started, "ra_pid": ra_pid}
        ready = self._ready(pfs, motion)
        if ra is not None and ra.status == "success" and (not ready or ra_at <= pfs_at):
            stats = {**ra.stats, "winner": "ra", "race": {**race, "pfs": pfs.stats},
                     "planning_time_s": time.monotonic() - started}
            return replace(ra, stats=stats)
        stats = {**pfs.stats, "winner": "pfs" if ready else None,
                 "race": {**race, "ra": None if ra is None else ra.stats},
                 "motion": motion if motion is not None else dict(self.ra.motion_note),
                 "planning_time_s": time.monotonic() - started}
        if ready:
            checked = motion is None or motion["status"] == "ok"
            stats["library_added"] = self._grow(pfs) if checked else \
                "not added: its motion was not checked (interrupted)"
            return replace(pfs, stats=stats)
        ra_message = "" if ra is None else f"; RA: {ra.message}"
        if pfs.status != "success":
            return replace(pfs, stats=stats, message=pfs.message + ra_message)
        assert motion is not None
        stats["library_added"] = "not added: its motion failed"
        stopped = motion["status"] == "stopped" or ra is None or ra.status == "timeout"
        message = (f"PFS's plan ({len(pfs.steps)} transitions) failed its motion: "
                   + ("optimisation failure" if motion["status"] == "failed" else motion["status"])
                   + f" at transition {motion['failed_transition']} ({motion['reason']}: {motion['message']})"
                   + ra_message)
        status = "error" if motion["status"] == "error" else "timeout" if stopped else "no_plan"
        return PlanOutcome(status, message, [self.context.environment.start], [], [], stats)

    def _grow(self, pfs: PlanOutcome) -> Any:
        """Alg. 2 on PFS's plan: the new plan's id, ``None`` when not novel, or why it was not tried."""
        if not self.config.grow:  # type: ignore[attr-defined]
            return "off (grow=false)"
        if not getattr(self.library.config, "path", ""):
            return "not added: the shipped library is read-only (give plan_library.path=FILE to grow one)"
        environment = self.context.environment
        plan = LibraryPlan(tuple(pfs.stances), tuple(step.transition.action for step in pfs.steps),
                           self.context.robot.name,
                           {"environment": {"name": environment.name, "sha256": environment.sha256,
                                            "document": environment.document},
                            "seed": self.context.seed, "config": {"planner": "pfs_ra"},
                            "planning_time_s": pfs.stats.get("planning_time_s")})
        return self.library.add([plan])[0]


__all__ = ["PfsRa", "PfsRaConfig", "motion_verdict"]
