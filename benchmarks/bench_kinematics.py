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

``--baseline REV`` (issue 10, target 5) instead compares the checker of this checkout with the one of
``REV`` (a git worktree made in a temporary directory, removed afterwards; ``--current REV2`` puts a
worktree of ``REV2`` in the checkout's place): part (a) only, with a fixed
expansion budget (``--max-expansions``) so that both check the same candidates, each run in its own
subprocess with that revision's ``core/`` and ``plugins/`` first on ``PYTHONPATH`` (the modules each
imported are checked to come from its tree), the two revisions alternating ``--repeats`` times per seed.
It prints, per seed and over all seeds, the median time per candidate that needed an IK solve for each
revision (the median of the per-repeat medians), their ratio, and whether the sequences of verdicts
(one rejection reason or ``null`` per candidate, in checking order) are identical (``--time-limit`` is not
used: the budget is the expansion count); the first differing candidates are listed.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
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


ROOT = Path(__file__).resolve().parents[1]


def plan(scene: str, seed: int, feasibility: str, time_limit: float,
         max_expansions: int | None = None) -> tuple[Any, Any, Any, Any]:
    cfg, registry = compose([f"env={scene}", f"seed={seed}", f"feasibility={feasibility}",
                             "search.stop_at_first=true", "progress=false", "plot=null"])
    environment = load_env(scene, seed)
    robot = robot_of(cfg)
    planner = build_planner(cfg, registry, environment, robot)
    checkers = [c for c in planner.graph.checkers if isinstance(c, Kinematics)]  # type: ignore[attr-defined]
    for checker in checkers:
        checker.record_timings = True
    outcome = planner.plan(SearchLimits(time_limit=time_limit, max_expansions=max_expansions))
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


# ---------------------------------------------------------------------- --baseline REV


def trace(scene: str, seed: int, time_limit: float, max_expansions: int) -> dict[str, Any]:
    """Part (a) with every candidate's verdict, whether it needed a solve, and its check time."""
    verdicts: list[str | None] = []
    original = Kinematics.reject

    def recording(self: Kinematics, transitions: Any) -> list[str | None]:
        out = original(self, transitions)
        verdicts.extend(out)
        return out

    Kinematics.reject = recording  # type: ignore[method-assign]
    try:
        outcome, checker, _, _ = plan(scene, seed, "[quasistatic,kinematics]", time_limit, max_expansions)
    finally:
        Kinematics.reject = original  # type: ignore[method-assign]
    assert checker is not None
    modules = {name: getattr(m, "__file__", None) for name, m in list(sys.modules.items())
               if name.split(".")[0] in ("clamber", "clamber_kinematics")}
    return {"verdicts": verdicts, "solved": checker.solved, "times": checker.timings, "status": outcome.status,
            "expansions": outcome.stats.get("expansions"), "modules": modules}


def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


@contextlib.contextmanager
def worktree(rev: str) -> Any:
    """A detached git worktree of ``rev`` in a temporary directory, removed on exit."""
    sha = git("rev-parse", "--verify", f"{rev}^{{commit}}")
    parent = Path(tempfile.mkdtemp(prefix="clamber-bench-kinematics-"))
    path = parent / sha[:12]
    git("worktree", "add", "--detach", "--quiet", str(path), sha)
    try:
        yield sha[:7], path
    finally:
        git("worktree", "remove", "--force", str(path))
        shutil.rmtree(parent, ignore_errors=True)


def traced_run(root: Path, scene: str, seed: int, time_limit: float, max_expansions: int) -> dict[str, Any]:
    """:func:`trace` in a subprocess importing ``root``'s clamber (checked)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(str(root / sub) for sub in ("core", "plugins"))
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = Path(f.name)
    try:
        proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--trace", str(seed), "--scene", scene,
                               "--time-limit", str(time_limit), "--max-expansions", str(max_expansions),
                               "--trace-out", str(out)], env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"trace of {root} seed {seed} failed:\n{proc.stderr[-3000:]}")
        result = json.loads(out.read_text())
    finally:
        out.unlink(missing_ok=True)
    foreign = [f"{n}: {p}" for n, p in result.pop("modules").items()
               if p and not Path(p).resolve().is_relative_to(root.resolve())]
    if foreign:
        raise RuntimeError(f"the run of {root} imported modules of another tree: {foreign[:3]}")
    return result


def solved_median(result: dict[str, Any]) -> float:
    times = [t for t, flag in zip(result["times"], result["solved"]) if flag]
    return float(np.median(times)) * 1e3 if times else float("nan")


def compare(args: argparse.Namespace) -> dict[str, Any]:
    """Alternate baseline and current runs of :func:`trace`; medians, ratio, verdict identity."""
    report: dict[str, Any] = {"scene": args.scene, "seeds": args.seeds, "max_expansions": args.max_expansions,
                              "repeats": args.repeats, "machine": platform.platform(), "seeds_detail": []}
    with contextlib.ExitStack() as stack:
        sha, base_root = stack.enter_context(worktree(args.baseline))
        report["baseline"] = sha
        if args.current:
            report["current"], current_root = stack.enter_context(worktree(args.current))
        else:
            dirty = git("status", "--porcelain", "--untracked-files=no", "--", "core", "plugins")
            report["current"], current_root = git("rev-parse", "--short=7", "HEAD") + ("+worktree" if dirty else ""), ROOT
        load = [os.getloadavg()[0]]
        all_base: list[float] = []
        all_cur: list[float] = []
        identical = True
        for seed in range(args.seeds):
            medians: dict[str, list[float]] = {"baseline": [], "current": []}
            pooled: dict[str, list[float]] = {"baseline": [], "current": []}
            runs: dict[str, dict[str, Any]] = {}
            for _ in range(args.repeats):
                for label, root in (("baseline", base_root), ("current", current_root)):
                    result = traced_run(root, args.scene, seed, 3600.0, args.max_expansions)
                    medians[label].append(solved_median(result))
                    pooled[label] += [t for t, flag in zip(result["times"], result["solved"]) if flag]
                    previous = runs.setdefault(label, result)
                    if previous["verdicts"] != result["verdicts"]:
                        raise RuntimeError(f"{label} is not deterministic on seed {seed}")
                    load.append(os.getloadavg()[0])
            base, cur = runs["baseline"], runs["current"]
            same = base["verdicts"] == cur["verdicts"] and base["solved"] == cur["solved"]
            identical &= same
            differing = [{"candidate": k, "baseline": a, "current": b}
                         for k, (a, b) in enumerate(zip(base["verdicts"], cur["verdicts"])) if a != b][:10]
            b_ms, c_ms = float(np.median(medians["baseline"])), float(np.median(medians["current"]))
            all_base += pooled["baseline"]
            all_cur += pooled["current"]
            detail = {"seed": seed, "candidates": len(cur["verdicts"]), "solved": int(sum(cur["solved"])),
                      "expansions": cur["expansions"], "status": cur["status"],
                      "baseline_ms": round(b_ms, 4), "current_ms": round(c_ms, 4), "ratio": round(b_ms / c_ms, 2),
                      "baseline_medians_ms": [round(m, 4) for m in medians["baseline"]],
                      "current_medians_ms": [round(m, 4) for m in medians["current"]],
                      "identical_verdicts": same, "differing": differing,
                      "accepted": sum(v is None for v in cur["verdicts"])}
            report["seeds_detail"].append(detail)
            log(f"seed {seed}: {detail['solved']} solved candidates, baseline {b_ms:.3f} ms, current {c_ms:.3f} ms "
                f"(x{b_ms / c_ms:.2f}), verdicts {'identical' if same else 'DIFFER'}")
        b_all, c_all = float(np.median(all_base)) * 1e3, float(np.median(all_cur)) * 1e3
        report["summary"] = {"solved_candidates_per_run": len(all_cur) // args.repeats,
                             "baseline_median_ms": round(b_all, 4), "current_median_ms": round(c_all, 4),
                             "ratio": round(b_all / c_all, 2), "ratio_new_to_old": round(c_all / b_all, 3),
                             "identical_verdicts": identical,
                             "load_average": [round(min(load), 2), round(float(np.median(load)), 2),
                                              round(max(load), 2)]}
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="rubble_corridor")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--time-limit", type=float, default=30.0)
    parser.add_argument("--baseline", help="compare the checker with this revision's (see the module docstring)")
    parser.add_argument("--current", help="with --baseline: compare this revision (a worktree too) instead of the checkout")
    parser.add_argument("--max-expansions", type=int, default=150, help="expansion budget of --baseline runs")
    parser.add_argument("--repeats", type=int, default=3, help="alternations per seed of --baseline")
    parser.add_argument("--trace", type=int, help=argparse.SUPPRESS)   # one seed's traced part (a), internal
    parser.add_argument("--trace-out", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.trace is not None:
        result = trace(args.scene, args.trace, args.time_limit, args.max_expansions)
        Path(args.trace_out).write_text(json.dumps(result))
        return 0
    if args.baseline:
        print(json.dumps(compare(args), indent=1))
        return 0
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
