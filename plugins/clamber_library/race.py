"""The Ch. IV framework (§4.3, Fig. 4.1): PFS and RA in parallel processes; the first valid plan wins.

``planner=pfs_ra`` runs RA (:class:`~clamber_library.planner.RetrieveAndAdapt`) in a child process
forked from the planner (the ``fork`` start method: the strategies built by the composition are
inherited, nothing is pickled but the child's outcome) while PFS plans in the calling process.
Both honour the command's time limit; an interrupt (Ctrl-C: the CLI sets ``limits.stop``) stops
PFS, which returns its best plan so far as it does alone, and the child is terminated and joined —
no process outlives :meth:`PfsRa.plan`. The child ignores SIGINT itself (the parent decides) and
stops when its parent dies.

A plan PFS found is *novel* when it is at least d_min from every stored plan (Alg. 2): it is added
to the library (the library grows with use) — unless the library is the read-only one shipped in
the package, which is never written (give ``plan_library.path=`` a library of your own to grow).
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
from clamber.interfaces.plan_library import LibraryPlan, PlanLibrary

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
    motion, adaptations, repair_radius
        RA's motion generator (``ces``; ``""`` for none), adaptations and repair radius, as
        :class:`~clamber_library.planner.RaConfig`.
    grow
        Add a novel PFS plan to the library (Alg. 2). The shipped library is never written.
    """

    name: str = "pfs_ra"
    motion: str = "ces"
    adaptations: list[str] = field(default_factory=lambda: list(ADAPTATIONS))
    repair_radius: float = option(0.15, ge=0)
    grow: bool = True


def _ra_child(connection: Any, ra: RetrieveAndAdapt, limits: SearchLimits, parent: int) -> None:
    """The child: RA within the same clock, its outcome sent back; stops when the parent dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    stop = threading.Event()

    def watch_parent() -> None:
        while not stop.wait(0.2):
            if os.getppid() != parent:
                stop.set()

    threading.Thread(target=watch_parent, daemon=True).start()
    outcome = ra.plan(replace(limits, stop=stop, on_progress=None, on_solution=None))
    connection.send(outcome)
    connection.close()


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
                             repair_radius=config.repair_radius)
        self.ra = RetrieveAndAdapt(ra_config, context, plan_library=plan_library, transition=transition,
                                   feasibility=feasibility, edge_cost=edge_cost)

    def plan(self, limits: SearchLimits) -> PlanOutcome:
        started = limits.started if limits.started is not None else time.monotonic()
        limits = replace(limits, started=started)
        receiver, sender = multiprocessing.get_context("fork").Pipe(duplex=False)
        child = multiprocessing.get_context("fork").Process(
            target=_ra_child, args=(sender, self.ra, limits, os.getpid()), daemon=True, name="clamber-ra")
        child.start()
        sender.close()
        pfs_stop = threading.Event()
        received: dict[str, Any] = {}

        def watch() -> None:
            """Forward an interrupt to PFS; stop PFS as soon as RA's valid plan arrives."""
            while not pfs_stop.is_set():
                if limits.stop.is_set():
                    pfs_stop.set()
                elif "ra" not in received and receiver.poll(POLL_S):
                    try:
                        received["ra"] = receiver.recv()
                    except EOFError:   # the child died without an outcome
                        received["ra"] = None
                    received["ra_at"] = time.monotonic()
                    if received["ra"] is not None and received["ra"].status == "success":
                        pfs_stop.set()
                elif "ra" in received:
                    pfs_stop.wait(POLL_S)

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        try:
            pfs = self.pfs.plan(replace(limits, stop=pfs_stop))
            pfs_at = time.monotonic()
            if pfs.status != "success" and not limits.stop.is_set():
                # PFS gave up first (exhausted): RA keeps its own clock; wait for its answer
                while child.is_alive() and "ra" not in received and not limits.stop.is_set():
                    child.join(POLL_S)
        finally:
            pfs_stop.set()
            watcher.join()
            if "ra" not in received and receiver.poll(0):
                try:
                    received["ra"], received["ra_at"] = receiver.recv(), time.monotonic()
                except EOFError:   # the child died without an outcome
                    received["ra"] = None
            self._end(child)
            receiver.close()
        return self._winner(pfs, pfs_at, received.get("ra"), received.get("ra_at", math.inf), started, child.pid)

    @staticmethod
    def _end(child: Any) -> None:
        """Terminate and join the child (kill it after :data:`JOIN_GRACE_S`): no orphan is left."""
        if child.is_alive():
            child.terminate()
            child.join(JOIN_GRACE_S)
        if child.is_alive():
            child.kill()
        child.join()

    def _winner(self, pfs: PlanOutcome, pfs_at: float, ra: PlanOutcome | None, ra_at: float,
                started: float, ra_pid: int) -> PlanOutcome:
        """The plan that was ready first (RA's or PFS's); a novel PFS plan grows the library."""
        race = {"pfs_status": pfs.status, "pfs_end_reason": pfs.stats.get("end_reason"),
                "pfs_time_s": pfs_at - started, "ra_status": None if ra is None else ra.status,
                "ra_time_s": None if ra is None else ra_at - started, "ra_pid": ra_pid}
        if ra is not None and ra.status == "success" and (pfs.status != "success" or ra_at <= pfs_at):
            stats = {**ra.stats, "winner": "ra", "race": {**race, "pfs": pfs.stats},
                     "planning_time_s": time.monotonic() - started}
            return replace(ra, stats=stats)
        stats = {**pfs.stats, "winner": "pfs" if pfs.status == "success" else None,
                 "race": {**race, "ra": None if ra is None else ra.stats},
                 "planning_time_s": time.monotonic() - started}
        if pfs.status == "success":
            stats["library_added"] = self._grow(pfs)
            return replace(pfs, stats=stats)
        message = pfs.message if ra is None else f"{pfs.message}; RA: {ra.message}"
        return replace(pfs, stats=stats, message=message)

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


__all__ = ["PfsRa", "PfsRaConfig"]
