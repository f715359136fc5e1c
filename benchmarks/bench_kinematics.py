#!/usr/bin/env python
"""Benchmark of clamber_kinematics on rubble_corridor (a script, not a test).

For each seed (a different rubble_corridor scene):

(a) PFS with ``feasibility=[quasistatic,kinematics]`` until its first plan:
    time to first plan, and the ``kinematics`` checker's time per candidate
    (median, p95, mean) — over every candidate that reached it, and over those
    that needed an IK solve (the others are rejected at once because their
    parent's lift-off configuration, solved once per parent and end effector,
    failed);
(b) PFS with ``feasibility=[quasistatic]`` until its first plan, then that
    plan re-checked transition by transition by the ``kinematics`` checker
    (the two critical configurations, warm-started along the plan) and turned
    into a joint trajectory (``clamber motion``): how many quasi-static plans
    fail whole-body IK, how many fail motion generation ("optimization
    failure", Fig. 4.6);
(c) motion generation of the plans of (a) as well; trajectory generation time
    per transition.

Prints one JSON object on stdout, progress on stderr. Usage::

    .venv/bin/python benchmarks/bench_kinematics.py [--seeds 5] [--time-limit 30] [--scene rubble_corridor]
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from typing import Any

import numpy as np

from clamber.app.cli import compose
from clamber.app.compose import build_planner, load_env, robot_of
from clamber.interfaces import SearchLimits
from clamber.model.types import State, Transition
from clamber_kinematics.checker import Kinematics
from clamber_kinematics.motion import MotionGenerator, MotionSettings


def log(message: str) -> None:
    print(f"bench_kinematics: {message}", file=sys.stderr, flush=True)


def plan(scene: str, seed: int, feasibility: str, time_limit: float) -> tuple[Any, Any, Any, Any]:
    cfg, registry = compose([f"env={scene}", f"seed={seed}", f"feasibility={feasibility}",
                             "search.stop_at_first=true", "progress=false", "plot=null"])
    environment = load_env(scene, seed)
    robot = robot_of(cfg)
    planner = build_planner(cfg, registry, environment, robot)
    checkers = [c for c in planner.graph.checkers if isinstance(c, Kinematics)]  # type: ignore[attr-defined]
    for checker in checkers:
        checker.record_timings = True
    outcome = planner.plan(SearchLimits(time_limit=time_limit))
    return outcome, (checkers[0] if checkers else None), environment, robot


def replay(checker: Kinematics, outcome: Any) -> tuple[int | None, str | None, list[float]]:
    """Check a plan's transitions in order with the checker; the first rejected one and its reason."""
    state = State(outcome.stances[0])
    times = []
    for k, step in enumerate(outcome.steps):
        child = State(outcome.stances[k + 1], last_moved=step.transition.action.end_effector)
        transition = Transition(state, step.transition.action, child)
        started = time.perf_counter()
        reason = checker.check(transition)
        times.append(time.perf_counter() - started)
        if reason is not None:
            return k, reason, times
        state = child
    return None, None, times


def motion(environment: Any, robot: Any, outcome: Any, settings: MotionSettings) -> dict[str, Any]:
    generator = MotionGenerator(robot, environment, settings)
    actions = [step.transition.action for step in outcome.steps]
    result = generator.generate(outcome.stances, actions)
    return {"status": result.status, "failed_transition": result.failed_transition, "reason": result.reason,
            "message": result.message, "frames": len(result.q), "transitions": len(actions),
            "time_s": result.time_s, "transition_times_s": result.transition_time_s}


def percentiles(values: list[float]) -> dict[str, float | int]:
    if not values:
        return {"n": 0}
    a = np.asarray(values) * 1e3
    return {"n": int(len(a)), "median_ms": round(float(np.median(a)), 4), "p95_ms": round(float(np.percentile(a, 95)), 4),
            "mean_ms": round(float(np.mean(a)), 4)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="rubble_corridor")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--time-limit", type=float, default=30.0)
    args = parser.parse_args(argv)
    settings = MotionSettings()
    report: dict[str, Any] = {"scene": args.scene, "seeds": args.seeds, "time_limit_s": args.time_limit,
                              "machine": platform.platform(), "python": platform.python_version(), "runs": []}
    candidate_times: list[float] = []
    solved_times: list[float] = []
    motion_transition_times: list[float] = []
    for seed in range(args.seeds):
        run: dict[str, Any] = {"seed": seed}
        # (a) PFS with the kinematics checker
        outcome, checker, environment, robot = plan(args.scene, seed, "[quasistatic,kinematics]", args.time_limit)
        times = checker.timings if checker is not None else []
        solved = [t for t, flag in zip(times, checker.solved) if flag] if checker is not None else []
        candidate_times += times
        solved_times += solved
        first = outcome.solutions[0]["time_s"] if outcome.solutions else None
        run["with_kinematics"] = {"status": outcome.status, "first_plan_s": first,
                                  "transitions": len(outcome.steps), "expansions": outcome.stats.get("expansions"),
                                  "rejections": outcome.stats.get("rejections"), "check": percentiles(times),
                                  "check_solved": percentiles(solved)}
        log(f"seed {seed}: with kinematics: {outcome.status}, first plan {first} s, "
            f"{len(times)} candidates checked, median {run['with_kinematics']['check'].get('median_ms')} ms, "
            f"{len(solved)} solved, median {run['with_kinematics']['check_solved'].get('median_ms')} ms")
        if outcome.status == "success":
            m = motion(environment, robot, outcome, settings)
            motion_transition_times += m.pop("transition_times_s")
            run["with_kinematics"]["motion"] = m
            log(f"seed {seed}: with kinematics: motion {m['status']} {m['message']}")
        # (b) PFS with the quasi-static checker only
        outcome_qs, _, environment_qs, robot_qs = plan(args.scene, seed, "[quasistatic]", args.time_limit)
        first_qs = outcome_qs.solutions[0]["time_s"] if outcome_qs.solutions else None
        run["quasistatic_only"] = {"status": outcome_qs.status, "first_plan_s": first_qs,
                                   "transitions": len(outcome_qs.steps)}
        if outcome_qs.status == "success":
            from clamber.interfaces import PlanningContext

            fresh = Kinematics(Kinematics.Config(), PlanningContext(environment_qs, robot_qs, seed))
            k, reason, replay_times = replay(fresh, outcome_qs)
            run["quasistatic_only"]["ik_failed_transition"] = k
            run["quasistatic_only"]["ik_reason"] = reason
            m = motion(environment_qs, robot_qs, outcome_qs, settings)
            motion_transition_times += m.pop("transition_times_s")
            run["quasistatic_only"]["motion"] = m
            log(f"seed {seed}: quasi-static only: first plan {first_qs} s, whole-body IK "
                f"{'ok' if k is None else f'fails at transition {k} ({reason})'}, motion {m['status']} {m['message']}")
        report["runs"].append(run)
    runs = report["runs"]
    qs_plans = [r["quasistatic_only"] for r in runs if r["quasistatic_only"]["status"] == "success"]
    kin_plans = [r["with_kinematics"] for r in runs if r["with_kinematics"]["status"] == "success"]
    report["summary"] = {
        "kinematics_check_per_candidate": percentiles(candidate_times),
        "kinematics_check_per_solved_candidate": percentiles(solved_times),
        "with_kinematics": {
            "plans": len(kin_plans),
            "first_plan_s": [r["with_kinematics"]["first_plan_s"] for r in runs],
            "first_plan_median_s": (float(np.median([p["first_plan_s"] for p in kin_plans])) if kin_plans else None),
            "motion_failures": sum(1 for p in kin_plans if p.get("motion", {}).get("status") != "ok"),
        },
        "quasistatic_only": {
            "plans": len(qs_plans),
            "first_plan_s": [r["quasistatic_only"]["first_plan_s"] for r in runs],
            "whole_body_ik_failures": sum(1 for p in qs_plans if p["ik_failed_transition"] is not None),
            "motion_failures": sum(1 for p in qs_plans if p["motion"]["status"] != "ok"),
        },
        "motion_time_per_transition": percentiles(motion_transition_times),
    }
    print(json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
