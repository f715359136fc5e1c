"""The race (``planner=pfs_ra``) checks PFS's plan with the same motion generator as RA's (§4.3, Fig. 4.6).

A plan that fails its motion is an *optimisation failure*: the race waits for RA and never adds the plan
to the library. The motion generator here is a real registered strategy, ``stride_limit``: it refuses a
transition that moves a foot further than ``max_stride`` (a swing the legs cannot make) and spends
``transition_time`` on each transition, as an optimiser spends time per transition; it keeps the
:class:`~clamber.interfaces.MotionGenerator` contract (:func:`clamber.testing.check_motion_generator`).

The scene is ``walk_flat_with_wall`` (goal 1.2 m ahead), where PFS (weighted A*) finds a 3-transition
plan whose second step moves the right foot 0.8 m — longer than ``max_stride`` = 0.65 m.
"""
from __future__ import annotations

import multiprocessing
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pytest
from omegaconf import OmegaConf

from clamber.app.cli import compose
from clamber.app.compose import build_planner, robot_of
from clamber.formats.plan import plan_document
from clamber.hookspecs import hookimpl
from clamber.interfaces import TIME_LIMIT, JointTrajectory, MotionGenerator, SearchLimits, StrategyConfig
from clamber.interfaces.plan_library import LibraryPlan
from clamber.model.types import FEET, Action, ActionType, Contact, Stance
from clamber.registry import Registry, build_registry
from clamber.scenes import load_scene
from clamber.testing import check_motion_generator
from clamber.validate import validate_plan

from clamber_library.datagen import library_subset
from clamber_library.library import shipped_library
from clamber_library.planner import LIBRARY_EXHAUSTED
from clamber_library.store import PlanStore

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
SCENE = "walk_flat_with_wall"
#: PFS as fast as it gets on the scene (0.1 s): weighted A* with the default heuristic, quasi-static checks
RACE = ["planner=pfs_ra", "plan_library=sqlite", "search=weighted_astar", f"env={SCENE}", "plot=null",
        "progress=false"]


class StrideLimit(MotionGenerator):
    """Refuses a foot moved further than ``max_stride`` (m) in one transition; one frame per stance."""

    @dataclass
    class Config(StrategyConfig):
        name: str = "stride_limit"
        max_stride: float = 0.65
        transition_time: float = 0.0

    def generate(self, stances: Sequence[Stance], actions: Sequence[Action],
                 deadline: float | None = None) -> JointTrajectory:
        config = self.config
        for k, action in enumerate(actions):
            if deadline is not None and time.monotonic() >= deadline:
                return JointTrajectory("failed", k, TIME_LIMIT, f"stopped at transition {k}")
            time.sleep(config.transition_time)  # type: ignore[attr-defined]
            ee = action.end_effector
            if action.type is ActionType.MOVE and ee in FEET:
                stride = float(np.linalg.norm(stances[k + 1][ee].position - stances[k][ee].position))
                if stride > config.max_stride:  # type: ignore[attr-defined]
                    return JointTrajectory("failed", k, "stride", f"transition {k}: {ee} moved {stride:.2f} m")
        return JointTrajectory("ok", q=[np.mean([c.position for c in s], axis=0) for s in stances],
                               transition=list(range(-1, len(actions))),
                               in_contact=[sorted(s.end_effectors) for s in stances])


class SlowStrideLimit(StrideLimit):
    """``stride_limit`` spending 0.6 s on each transition."""

    @dataclass
    class Config(StrideLimit.Config):
        name: str = "slow_stride_limit"
        transition_time: float = 0.6


class StubbornStrideLimit(StrideLimit):
    """``stride_limit`` spending 30 s on each transition (it sees the deadline only between transitions)."""

    @dataclass
    class Config(StrideLimit.Config):
        name: str = "stubborn_stride_limit"
        transition_time: float = 30.0


class AnyStride(StrideLimit):
    """``stride_limit`` with a 100 m limit: every sequence passes."""

    @dataclass
    class Config(StrideLimit.Config):
        name: str = "any_stride"
        max_stride: float = 100.0


class StridePlugin:
    @hookimpl
    def clamber_motion_generators(self):  # type: ignore[no-untyped-def]
        return {"stride_limit": StrideLimit, "slow_stride_limit": SlowStrideLimit, "any_stride": AnyStride,
                "stubborn_stride_limit": StubbornStrideLimit}


@pytest.fixture(scope="module")
def registry() -> Registry:
    manager = build_registry().manager
    manager.register(StridePlugin(), name="test_stride_limit")
    return Registry(manager)


def race(registry: Registry, overrides: list[str], time_limit: float = 20.0,
         stop: threading.Event | None = None) -> tuple[dict[str, Any], Any]:
    """Compose the race's overrides with ``registry``, plan the scene, return (validated document, outcome).

    ``stop``: the interrupt (``limits.stop``, what Ctrl-C sets in ``clamber plan``)."""
    cfg, registry = compose([*RACE, f"time_limit={time_limit}", *overrides], registry=registry)
    environment, robot = load_scene(SCENE, 0), robot_of(cfg)
    before = set(multiprocessing.active_children())
    limits = SearchLimits(time_limit=time_limit) if stop is None else SearchLimits(time_limit=time_limit, stop=stop)
    outcome = build_planner(cfg, registry, environment, robot).plan(limits)
    assert set(multiprocessing.active_children()) <= before, "the race left a child process"
    document = plan_document(outcome, environment, robot, OmegaConf.to_container(cfg, resolve=True))
    report = validate_plan(document, environment, robot)
    assert report.ok, report.summary()
    return document, outcome


def short_stride_library(path: Path) -> Path:
    """A library of one plan of the scene that strides at most 0.6 m: left 0.3 m, then 0.6 m steps."""
    environment = load_scene(SCENE, 0)
    stances, actions = [environment.start], []
    for ee, x in (("left_foot", 0.3), ("right_foot", 0.6), ("left_foot", 0.9), ("right_foot", 1.2)):
        foot = stances[-1][ee]
        stances.append(stances[-1].replace(Contact(ee, foot.position + np.array([x - foot.position[0], 0, 0]),
                                                   foot.rotation, foot.surface)))
        actions.append(Action(ee, ActionType.MOVE))
    assert environment.reached_goal(stances[-1])
    store = PlanStore(path, robot="talos", create=True)
    provenance = {"environment": {"name": environment.name, "sha256": environment.sha256,
                                  "document": environment.document}, "seed": 0}
    assert store.add(LibraryPlan(tuple(stances), tuple(actions), "talos", provenance)) is not None
    store.recluster()
    store.close()
    return path


@pytest.fixture
def one_plan(tmp_path: Path) -> Path:
    """A library of the shipped library's first plan (2-4 m: RA exhausts it on the scene)."""
    library = tmp_path / "one.sqlite"
    assert library_subset(shipped_library("talos"), library, 1) == 1
    return library


def test_the_stride_limit_keeps_the_motion_generator_contract(registry: Registry) -> None:
    from clamber.interfaces import PlanningContext
    from clamber.model.robot import load_robot

    environment = load_scene(SCENE, 0)
    context = PlanningContext(environment, load_robot("talos"), 0, strategies=registry)
    stances = [environment.start]
    for ee, x in (("left_foot", 0.4), ("right_foot", 1.2)):
        foot = stances[-1][ee]
        stances.append(stances[-1].replace(Contact(ee, foot.position + np.array([x, 0, 0]), foot.rotation, 0)))
    actions = [Action("left_foot", ActionType.MOVE), Action("right_foot", ActionType.MOVE)]
    for name in ("stride_limit", "any_stride"):
        check_motion_generator(registry.build("motion_generator", {"name": name}, context), stances, actions)
    failed = registry.build("motion_generator", {"name": "stride_limit"}, context).generate(stances, actions)
    assert (failed.status, failed.failed_transition, failed.reason) == ("failed", 1, "stride")
    assert registry.build("motion_generator", {"name": "any_stride"}, context).generate(stances, actions).status == "ok"


def test_a_pfs_plan_that_fails_its_motion_is_an_optimisation_failure_not_added(registry: Registry,
                                                                                 one_plan: Path) -> None:
    """PFS's plan strides 0.8 m and RA exhausts its one plan: no plan, and the library keeps its one plan."""
    document, outcome = race(registry, ["planner.motion=stride_limit", f"plan_library.path={one_plan}"])
    race_stats = outcome.stats["race"]
    assert race_stats["pfs_status"] == "success" and race_stats["ra_status"] == LIBRARY_EXHAUSTED
    motion = race_stats["pfs_motion"]
    assert (motion["generator"], motion["status"], motion["reason"], motion["failed_transition"]) == \
        ("stride_limit", "failed", "stride", 1)
    assert outcome.status == "no_plan" and document["status"] == "no_plan"
    assert outcome.stats["winner"] is None and "optimisation failure" in outcome.message
    assert outcome.stats["library_added"] == "not added: its motion failed"
    store = PlanStore(one_plan, robot="talos")
    assert len(store) == 1
    store.close()


def test_a_pfs_plan_that_passes_its_motion_wins_and_grows_the_library(registry: Registry, one_plan: Path) -> None:
    document, outcome = race(registry, ["planner.motion=any_stride", f"plan_library.path={one_plan}"])
    assert outcome.status == "success" and outcome.stats["winner"] == "pfs"
    assert outcome.stats["race"]["pfs_motion"]["status"] == "ok" and outcome.stats["motion"]["status"] == "ok"
    assert outcome.stats["motion"]["frames"] == len(outcome.stances)
    assert outcome.stats["library_added"] == 2


def test_after_pfs_plans_optimisation_failure_the_race_waits_for_ra(registry: Registry, tmp_path: Path) -> None:
    """0.6 s per transition: PFS's plan (found in ~0.1 s) fails at its second transition (~1.3 s); RA's
    plan, the library's short-stride plan of the scene, passes its four transitions (~2.6 s) and wins."""
    library = short_stride_library(tmp_path / "short.sqlite")
    document, outcome = race(registry, ["planner.motion=slow_stride_limit", f"plan_library.path={library}"])
    race_stats = outcome.stats["race"]
    assert race_stats["pfs_status"] == "success"
    assert race_stats["pfs_motion"]["status"] == "failed" and race_stats["pfs_motion"]["failed_transition"] == 1
    assert outcome.status == "success" and outcome.stats["winner"] == "ra", outcome.message
    assert race_stats["ra_time_s"] > race_stats["pfs_motion"]["at_s"]
    assert outcome.stats["motion"] == {"generator": "slow_stride_limit", "status": "ok", "frames": 5}
    assert document["stats"]["plan_id"] == 1 and len(document["transitions"]) == 4
    store = PlanStore(library, robot="talos")
    assert len(store) == 1
    store.close()


def test_an_interrupt_during_pfs_motion_returns_pfs_plan_at_once_unchecked(registry: Registry,
                                                                           one_plan: Path) -> None:
    """Ctrl-C while PFS's plan is in its (30 s per transition) motion: PFS's plan comes back as PFS alone
    returns it at an interrupt, at once (not 30 s later); the motion process is gone; the plan is not added."""
    stop = threading.Event()
    timer = threading.Timer(1.5, stop.set)
    timer.start()
    try:
        _, outcome = race(registry, ["planner.motion=stubborn_stride_limit", f"plan_library.path={one_plan}"],
                          stop=stop)
    finally:
        timer.cancel()
    motion = outcome.stats["race"]["pfs_motion"]
    assert outcome.status == "success" and outcome.stats["winner"] == "pfs"
    assert (motion["status"], motion["reason"]) == ("stopped", "interrupted")
    assert outcome.stats["planning_time_s"] < 1.5 + 3.0, outcome.stats["planning_time_s"]   # not 30 s
    assert outcome.stats["library_added"] == "not added: its motion was not checked (interrupted)"


def test_pfs_motion_that_overruns_the_deadline_is_stopped_there(registry: Registry, one_plan: Path) -> None:
    """A generator that looks at the deadline only every 30 s: the race stops it at the deadline (and a
    grace of JOIN_GRACE_S) and, with no verdict and RA exhausted, times out."""
    from clamber_library.race import JOIN_GRACE_S

    _, outcome = race(registry, ["planner.motion=stubborn_stride_limit", f"plan_library.path={one_plan}"],
                      time_limit=1.0)
    motion = outcome.stats["race"]["pfs_motion"]
    assert (motion["status"], motion["reason"]) == ("stopped", "time_limit")
    assert outcome.status == "timeout" and outcome.stats["winner"] is None
    assert outcome.stats["planning_time_s"] < 1.0 + JOIN_GRACE_S + 3.0, outcome.stats["planning_time_s"]


def test_the_benchmark_applies_the_motion_generator_to_pfs_alone(registry: Registry) -> None:
    """``bench_library.py --motion``: PFS's first plan, then the motion generator; a refused plan is Fig.
    4.6's optimisation failure, an accepted one is found."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        import bench_library
    finally:
        sys.path.remove(str(BENCHMARKS))
    common = ["planner=pfs", "search=weighted_astar", f"env={SCENE}", "time_limit=20", "plot=null", "progress=false"]
    refused = bench_library.plan_once(common, motion="stride_limit", registry=registry)
    assert refused["status"] == "success" and refused["motion"]["status"] == "failed"
    assert bench_library.category(refused) == "optimisation_failure" and not refused["valid"]
    accepted = bench_library.plan_once(common, motion="any_stride", registry=registry)
    assert bench_library.category(accepted) == "found" and accepted["motion"]["status"] == "ok"
    out_of_time = {**refused, "status": "no_plan", "end_reason": "time_limit", "motion": None}  # PFS's no plan in time
    assert bench_library.category(out_of_time) == "timeout"
    summary = bench_library.summary({"pfs": {0: refused, 1: accepted, 2: out_of_time}}, [0, 1, 2])["pfs"]
    assert (summary["found"], summary["optimisation_failure"], summary["timeout"]) == (1, 1, 1)


def test_with_a_motion_generator_an_anytime_pfs_stops_at_its_first_plan_and_moves_it(registry: Registry,
                                                                                     tmp_path: Path) -> None:
    """ANA* would search to the deadline and leave its plan no time for the motion: in the race with a
    motion generator PFS stops at its first solution, whose motion then passes."""
    document, outcome = race(registry, ["planner.motion=any_stride", "search=ana_star",
                                        f"plan_library.path={tmp_path / 'empty.sqlite'}"], time_limit=10.0)
    assert outcome.status == "success" and outcome.stats["winner"] == "pfs"
    assert outcome.stats["race"]["pfs_motion"]["status"] == "ok"
    assert len(outcome.solutions) == 1
