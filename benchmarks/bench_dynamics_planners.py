#!/usr/bin/env python
"""Benchmark of the Ch. VI planners (§6.7, Figs. 6.8, 6.9, 6.11) — a script, not a test.

Runs, for every case, the dynamics-aware planner (``experiment=ch6_dynamic``)
and the quasi-static baseline (``experiment=ch6_quasistatic_baseline``) through
the same code path as ``clamber plan`` (:func:`clamber.app.cli.run_plan`), with
the planner object captured so that *every* anytime solution (states and
edges) is available, not only the plan kept.

Cases: ``steep_slope`` (30°, μ = 0.5: no plan for either planner, since
tan 30° > μ), ``slope_25``, ``wide_gap`` (with the gap presets
``ch6_dynamic_wide_gap`` / ``ch6_quasistatic_wide_gap``, plus the quasi-static
one with the default ``transition=contact_projection``), ``rubble_field`` and
``rubble_corridor`` seeds ``0 .. S-1`` (``--seeds``).

Each anytime solution of each run is optimized as a whole sequence with
``sequence_problem(stances, actions, talos, OptimizerSettings(), env).solve()``
(the §6.7 post-processing), in the order found (at most ``--max-sequences``
of them, evenly spread, always including the first ones up to the first
feasible one and the last one).

Per run (``planners``):

* ``status``, ``validation`` (``clamber validate``'s verdict on the plan),
  ``transitions``, ``palm_contacts`` (transitions placing a palm: ``add`` or
  ``move`` of a hand) and ``palm_transitions`` (any hand transition);
* ``first_solution_s`` — ``solutions[0].time_s``: seconds from the start of
  ``run_plan`` (environment loading and planner construction included) to
  the first contact sequence, dynamics unchecked;
* ``feasible_kept_s`` — time to the dynamically feasible plan the planner
  returned, had its search stopped as soon as it could: for ``pfs_dynamic``
  (latest solution first, §6.7) the search time of the *latest* anytime
  solution (the first one it optimizes; the kept one when no later one
  failed) plus the dynamics-optimization time of its attempts up to and
  including the kept one (``stats.dynamics_optimization``); for the baseline
  the search time of its final solution plus the optimization of that
  sequence. ``None`` when no sequence is dynamically feasible;
* ``first_feasible_s`` (``pfs_dynamic``) — when the planner knew its first
  dynamically feasible contact sequence: it certifies each anytime solution
  as soon as it is found, one convex solve each (search paused meanwhile),
  which decides feasibility exactly and gives a feasible trajectory
  (``planner.certify_found``, ``stats.first_feasible``; the analogue of
  Fig. 6.8, whose 0.098 s is the seed's search time to a sequence the
  networks predict feasible);
* ``feasible_online_s`` — time to the *first* dynamically feasible sequence
  had each anytime solution been *fully* optimized (the whole SCP) as soon as
  found (search paused meanwhile): ``min_j {time_s(j) + Σ_{i ≤ j} opt_s(i)}``
  over the feasible ``j``, from this script's optimizations;
* ``as_run_s`` — what the implementation really took: the search time
  (``stats.planning_time_s``, the whole time limit unless the search space
  was exhausted) plus all dynamics optimization after it;
* ``objective`` — whole-sequence dynamics objective of the plan (the
  ``dynamics`` block for ``pfs_dynamic``; the optimized final sequence for the
  baseline); ``predicted`` — Σ over its transitions of the network's
  predicted objective (the typed ``dynamics_prediction`` extension of its
  states, the plan's ``dynamics_prediction`` block);
* ``motion`` (rubble scenes) — :mod:`clamber_dynamics.trajectory_metrics` of
  that trajectory: mean/max of ‖l‖ (kg m/s), ‖l̇‖ (N), ‖k‖ (kg m²/s), ‖k̇‖
  (N m) over the samples/steps, mean/min CoP clearance (m) to the footprint
  edge over the contact-steps and the share of contact-steps with the CoP
  within 1 mm of the edge ("CoP at edge").

``fig_6_9``: per rubble scene and planner, the mean over the seeds where
*both* planners have a trajectory of each per-run quantity above (and the
number of such pairs). ``fig_6_11``: over the feasible anytime solutions of
the ``pfs_dynamic`` runs on the rubble scenes, the Pearson r and Spearman ρ
between the summed predicted objective and the optimized whole-sequence
objective, the ratio predicted / optimized (median, quartiles) and a robust
line fit (IRLS, Tukey bisquare, c = 4.685, MAD scale — MATLAB ``robustfit``,
after Holland & Welsch 1977), pooled, per scene and per run. Successive ANA*
solutions share most of their contacts, so the samples are not independent
(``n_distinct`` counts distinct contact sequences); the per-run rows show the
correlation that is not due to differences between scenes and seeds.
Dynamics-optimization times are this script's, measured after the search (the
plan's own for ``feasible_kept_s``), on whatever else the machine is running.

``--models DIR`` plans the ``pfs_dynamic`` runs with the models in ``DIR``
(``feasibility.dynamics.models`` and ``edge_cost.dynamics.models``; e.g.
``plugins/clamber_dynamics/models/talos/boundary``), the shipped default
otherwise; ``--dynamic-only`` skips the quasi-static baselines;
``--gap-seeds N`` runs ``wide_gap`` with seeds ``0 .. N-1``; ``--check
certify`` decides each anytime sequence with one convex solve
(``CentroidalProblem.certify``, exact for feasibility, 2–3× cheaper; no
optimized objective, so no Fig. 6.11 sample) instead of the whole SCP.

``proposals`` (issue #15, item 4): per scene, over the ``pfs_dynamic`` runs,
``found`` (plans that passed ``clamber validate``), the median
``first_feasible_s`` over the runs with one, and ``infeasible_share`` — of
the evenly spread anytime sequences checked (``--max-sequences``; the prefix
optimized up to the first feasible one is left out, since it holds only
infeasible ones by construction), the share the whole-sequence optimizer
finds infeasible (undecided ``time_limit`` verdicts excluded) — pooled over
the runs, with ``rejected_before_first`` (the planner's own
``stats.first_feasible.attempts − 1`` summed over the runs: sequences it
certified infeasible before its first feasible one).

Prints one JSON object on stdout, progress on stderr. Usage::

    .venv/bin/python benchmarks/bench_dynamics_planners.py [--seeds 2] [--time-limit 30] [--markdown PATH]
        [--scenes rubble_field ...] [--models DIR] [--dynamic-only] [--gap-seeds 1] [--check solve|certify]
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import platform
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory
from typing import Any, Iterator, Sequence

import numpy as np

from clamber.formats.plan import stance_from_document
from clamber.model.robot import load_robot
from clamber.model.types import HANDS, ActionType, Stance
from clamber_dynamics.planner import EDGE_DYNAMICS

DYNAMIC, BASELINE = "ch6_dynamic", "ch6_quasistatic_baseline"
RUBBLE = ("rubble_field", "rubble_corridor")
MOTION_KEYS = ("lmom", "lmom_rate", "amom", "amom_rate", "cop_clearance")


def log(message: str) -> None:
    print(f"bench_dynamics: {message}", file=sys.stderr, flush=True)


DYNAMIC_EXPERIMENTS = (DYNAMIC, "ch6_dynamic_wide_gap")


def cases(seeds: int, scenes: Sequence[str] | None = None, gap_seeds: int = 1,
          dynamic_only: bool = False) -> list[tuple[str, int, tuple[str, ...], list[str]]]:
    """(scene, seed, experiments, extra overrides) of every case (of ``scenes`` only, when given)."""
    out = [("steep_slope", 0, (DYNAMIC, BASELINE), []), ("slope_25", 0, (DYNAMIC, BASELINE), [])]
    for s in range(gap_seeds):
        out += [("wide_gap", s, ("ch6_dynamic_wide_gap", "ch6_quasistatic_wide_gap"), []),
                ("wide_gap", s, ("ch6_quasistatic_wide_gap",), ["transition=contact_projection"])]
    for scene in RUBBLE:
        out += [(scene, s, (DYNAMIC, BASELINE), []) for s in range(seeds)]
    if dynamic_only:
        out = [(scene, seed, tuple(e for e in experiments if e in DYNAMIC_EXPERIMENTS), extra)
               for scene, seed, experiments, extra in out]
    return [case for case in out if case[2] and (not scenes or case[0] in scenes)]


def model_overrides(experiment: str, models: Path | None) -> list[str]:
    """The overrides planning a ``pfs_dynamic`` experiment with the models in ``models`` (none: shipped)."""
    if models is None or experiment not in DYNAMIC_EXPERIMENTS:
        return []
    return [f"feasibility.dynamics.models={models}", f"edge_cost.dynamics.models={models}"]


@contextlib.contextmanager
def capture_planner() -> Iterator[dict[str, Any]]:
    """Patch ``clamber.app.compose.build_planner`` (``run_plan`` imports it per call) to keep the planner."""
    import clamber.app.compose as compose_module

    original, box = compose_module.build_planner, {}

    def build(*args: Any, **kwargs: Any) -> Any:
        planner = original(*args, **kwargs)
        box["planner"] = planner
        return planner

    compose_module.build_planner = build
    try:
        yield box
    finally:
        compose_module.build_planner = original


def run_once(scene: str, seed: int, experiment: str, extra: Sequence[str], time_limit: float,
             tmp: Path) -> tuple[dict[str, Any], Any, Any]:
    """(plan document, planner, composed config) of one ``clamber plan`` run."""
    from clamber.app.cli import compose, run_plan

    cfg, registry = compose([f"experiment={experiment}", f"env={scene}", f"seed={seed}", f"out={tmp / 'plan.json'}",
                             "plot=null", "progress=false", f"time_limit={time_limit}", *extra])
    with capture_planner() as box:
        _, doc = run_plan(cfg, registry, quiet=True)
    return doc, box["planner"], cfg


def sequence_of(solution: Any) -> tuple[list[Stance], list[tuple[str, ActionType]]]:
    stances = [s.stance for s in solution.states]
    actions = [(e.info.transition.action.end_effector, e.info.transition.action.type) for e in solution.edges]
    return stances, actions


def doc_sequence(doc: dict[str, Any]) -> tuple[list[Stance], list[tuple[str, ActionType]]]:
    stances = [stance_from_document(s) for s in doc["stances"]]
    return stances, [(t["end_effector"], ActionType(t["type"])) for t in doc["transitions"]]


def sequence_key(stances: Sequence[Stance], actions: Sequence[tuple[str, ActionType]]) -> tuple:
    return tuple(s.key() for s in stances), tuple((ee, a.value) for ee, a in actions)


class Optimizer:
    """Whole-sequence optimization with a cache (identical sequences are solved once, timed once)."""

    def __init__(self, robot: Any, environment: Any, check: str = "solve") -> None:
        from clamber.physics.centroidal import OptimizerSettings

        self.robot, self.environment, self.settings = robot, environment, OptimizerSettings()
        self.check = check
        self.cache: dict[tuple, tuple[Any, float]] = {}

    def __call__(self, stances: list[Stance], actions: list[tuple[str, ActionType]]) -> tuple[Any, float, bool]:
        """(result, seconds, cached)."""
        from clamber_dynamics.sequence import sequence_problem

        key = sequence_key(stances, actions)
        if key in self.cache:
            return (*self.cache[key], True)
        started = time.perf_counter()
        problem = sequence_problem(stances, actions, self.robot, self.settings, self.environment)
        result = problem.certify() if self.check == "certify" else problem.solve()
        self.cache[key] = (result, time.perf_counter() - started)
        return (*self.cache[key], False)


def chosen_indices(n: int, cap: int, feasible_prefix: int) -> list[int]:
    """Indices to optimize: ``0 .. feasible_prefix`` and up to ``cap`` spread evenly (first and last kept)."""
    spread = range(n) if cap <= 0 or n <= cap else np.unique(np.linspace(0, n - 1, cap).round().astype(int))
    return sorted(set(range(min(feasible_prefix + 1, n))) | {int(i) for i in spread})


def predicted_objective(states: Sequence[Any]) -> float | None:
    """Σ of the predicted objectives of the edges into ``states[1:]`` (``None`` where one has no prediction)."""
    predictions = [state.get(EDGE_DYNAMICS) for state in states[1:]]
    return None if any(p is None for p in predictions) else float(sum(p.objective for p in predictions))


def optimize_solutions(solutions: Sequence[Any], optimizer: Optimizer, dynamic: bool,
                       cap: int) -> list[dict[str, Any]]:
    """One record per optimized anytime solution, in the order found (``spread``: in the even sample)."""
    records: dict[int, dict[str, Any]] = {}
    n = len(solutions)
    spread = set(range(n)) if cap <= 0 or n <= cap else {int(i) for i in np.linspace(0, n - 1, cap).round()}

    def record(i: int) -> dict[str, Any]:
        stances, actions = sequence_of(solutions[i])
        result, seconds, cached = optimizer(stances, actions)
        predicted = predicted_objective(solutions[i].states) if dynamic else None
        return {"index": i, "time_s": solutions[i].time_s, "cost": solutions[i].cost, "transitions": len(actions),
                "status": result.status, "feasible": result.feasible, "opt_s": 0.0 if cached else seconds,
                "objective": result.objective if result.feasible and result.status != "certified" else None,
                "predicted": predicted, "spread": i in spread, "key": hash(sequence_key(stances, actions))}

    prefix = 0                                  # optimize in order until the first feasible one
    while prefix < len(solutions):
        records[prefix] = record(prefix)
        if records[prefix]["feasible"]:
            break
        prefix += 1
    for i in chosen_indices(len(solutions), cap, prefix):
        if i not in records:
            records[i] = record(i)
    return [records[i] for i in sorted(records)]


def online_time(records: Sequence[dict[str, Any]]) -> float | None:
    """``time_s(j) + Σ_{i≤j} opt_s(i)`` for the first feasible ``j`` (records must hold the prefix)."""
    spent = 0.0
    for expected, r in enumerate(records):
        if r["index"] != expected:
            return None
        spent += r["opt_s"]
        if r["feasible"]:
            return r["time_s"] + spent
    return None


def palm_counts(doc: dict[str, Any]) -> tuple[int, int]:
    hands = [t for t in doc["transitions"] if t["end_effector"] in HANDS]
    return sum(t["type"] in ("add", "move") for t in hands), len(hands)


def base_row(scene: str, seed: int, experiment: str, extra: Sequence[str], doc: dict[str, Any],
             wall: float) -> dict[str, Any]:
    palms, hand_transitions = palm_counts(doc)
    validation = doc["stats"].get("validation")
    block = doc.get(EDGE_DYNAMICS.name)
    first = doc["stats"].get("first_feasible")
    return {"scene": scene, "seed": seed, "experiment": experiment, "overrides": list(extra),
            "status": doc["status"], "message": doc["message"], "balance": doc["balance"],
            "validation_ok": validation == "passed", "validation": validation,
            "transitions": len(doc["transitions"]), "palm_contacts": palms, "palm_transitions": hand_transitions,
            "solutions": len(doc["solutions"]), "wall_s": wall, "candidates": doc["stats"].get("candidates"),
            "rejections": doc["stats"].get("rejections"),
            "planning_time_s": doc["stats"].get("planning_time_s"),
            "first_solution_s": doc["solutions"][0]["time_s"] if doc["solutions"] else None,
            "first_feasible_s": first["time_s"] if first else None,
            "predicted": (float(sum(block["objective"])) if block and doc["transitions"]
                          and None not in block["objective"] else None)}


def dynamic_timing(doc: dict[str, Any], solutions: Sequence[Any]) -> dict[str, Any]:
    """``feasible_kept_s`` / ``as_run_s`` of a ``pfs_dynamic`` run from its stats (see the docstring)."""
    attempts = doc["stats"].get("dynamics_optimization", [])
    spent = sum(a["time_s"] for a in attempts)
    out: dict[str, Any] = {"dynamics_attempts": len(attempts), "dynamics_optimization_s": spent,
                           "as_run_s": (doc["stats"].get("planning_time_s") or 0.0) + spent,
                           "feasible_kept_s": None, "kept_solution": None}
    if "dynamics" in doc and attempts and solutions:
        out["kept_solution"] = attempts[-1]["solution"]
        out["feasible_kept_s"] = solutions[-1].time_s + spent      # attempts stop at the kept one
        out["objective"] = doc["dynamics"]["objective"]
    return out


def baseline_timing(doc: dict[str, Any], optimizer: Optimizer, solutions: Sequence[Any]) -> tuple[dict, Any]:
    """Optimize the baseline plan's sequence (§6.7); its timings and the result (None without a plan)."""
    if doc["status"] != "success":
        return {"as_run_s": doc["stats"].get("planning_time_s"), "feasible_kept_s": None}, None
    result, seconds, _ = optimizer(*doc_sequence(doc))
    out = {"dynamics_status": result.status, "dynamics_optimization_s": seconds,
           "as_run_s": (doc["stats"].get("planning_time_s") or 0.0) + seconds, "feasible_kept_s": None}
    if result.feasible:
        out["objective"] = result.objective
        out["feasible_kept_s"] = (solutions[-1].time_s if solutions else doc["solutions"][-1]["time_s"]) + seconds
    return out, (result if result.feasible else None)


def motion(doc: dict[str, Any], result: Any, robot: Any) -> dict[str, Any] | None:
    """Fig. 6.9 measures of the plan's trajectory (the dynamics block, else the baseline's optimization)."""
    from clamber_dynamics.trajectory_metrics import result_metrics, robot_sizes, trajectory_metrics

    if "dynamics" in doc:
        return trajectory_metrics(doc["dynamics"], doc["stances"], robot_sizes(robot))
    if result is not None:
        return result_metrics(result, doc_sequence(doc)[0], robot)
    return None


def bench_run(scene: str, seed: int, experiment: str, extra: Sequence[str], args: argparse.Namespace,
              robot: Any, tmp: Path) -> dict[str, Any]:
    started = time.perf_counter()
    doc, planner, cfg = run_once(scene, seed, experiment, [*extra, *model_overrides(experiment, args.models)],
                                 args.time_limit, tmp)
    dynamic = str(cfg.planner.name) == "pfs_dynamic"
    row = base_row(scene, seed, experiment, extra, doc, time.perf_counter() - started)
    search = planner.search_result
    solutions = list(search.solutions) if search is not None else []
    optimizer = Optimizer(robot, planner.context.environment, args.check)
    records = optimize_solutions(solutions, optimizer, dynamic, args.max_sequences)
    if dynamic:
        row.update(dynamic_timing(doc, solutions))
        result = None
    else:
        timing, result = baseline_timing(doc, optimizer, solutions)
        row.update(timing)
    row["feasible_online_s"] = online_time(records)
    row["anytime_found"], row["anytime"] = len(solutions), records
    first = doc["stats"].get("first_feasible")
    row["rejected_before_first"] = first["attempts"] - 1 if first else None
    if scene in RUBBLE:
        row["motion"] = motion(doc, result, robot)
    return row


def bench_planners(args: argparse.Namespace) -> list[dict[str, Any]]:
    robot = load_robot("talos")
    rows = []
    with TemporaryDirectory() as tmp:
        log("warm-up (imports, model loading; not measured): ch6_dynamic on flat")
        run_once("flat", 0, DYNAMIC, ["search.stop_at_first=true", *model_overrides(DYNAMIC, args.models)],
                 10.0, Path(tmp))
        for scene, seed, experiments, extra in cases(args.seeds, args.scenes, args.gap_seeds, args.dynamic_only):
            for experiment in experiments:
                log(f"{experiment} on {scene} seed {seed} {' '.join(extra)}")
                row = bench_run(scene, seed, experiment, extra, args, robot, Path(tmp))
                log(f"  {row['status']}, {row['transitions']} transitions, {row['palm_contacts']} palms, "
                    f"objective {row.get('objective')}, {row['anytime_found']} anytime solutions "
                    f"({len(row['anytime'])} optimized), {row['wall_s']:.1f} s")
                rows.append(row)
    return rows


# ------------------------------------------------------------------ Fig. 6.9 and Fig. 6.11

def _mean(values: Sequence[float | None]) -> float | None:
    kept = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(kept)) if kept else None


def fig_6_9(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per rubble scene and planner: means over the seeds where both planners have a trajectory."""
    out = []
    for scene in RUBBLE:
        by = {(r["experiment"], r["seed"]): r for r in rows if r["scene"] == scene and not r["overrides"]}
        seeds = sorted({s for (_, s) in by if all(by.get((e, s), {}).get("motion") for e in (DYNAMIC, BASELINE))})
        for experiment in (BASELINE, DYNAMIC):
            runs = [by[(experiment, s)] for s in seeds]
            entry: dict[str, Any] = {"scene": scene, "experiment": experiment, "pairs": len(seeds), "seeds": seeds,
                                     "objective": _mean([r.get("objective") for r in runs]),
                                     "transitions": _mean([r["transitions"] for r in runs]),
                                     "palm_contacts": _mean([r["palm_contacts"] for r in runs])}
            for key in MOTION_KEYS:
                stats = ("mean", "min", "edge_fraction") if key == "cop_clearance" else ("mean", "max")
                entry[key] = {s: _mean([r["motion"][key][s] for r in runs]) for s in stats}
            out.append(entry)
    return out


def robust_line(x: np.ndarray, y: np.ndarray, c: float = 4.685, iterations: int = 50) -> tuple[float, float]:
    """(slope, intercept) of y ≈ a x + b by IRLS with Tukey's bisquare weights (MAD scale)."""
    A = np.column_stack([x, np.ones_like(x)])
    w = np.ones_like(x)
    coef = np.zeros(2)
    for _ in range(iterations):
        sw = np.sqrt(w)
        new = np.linalg.lstsq(A * sw[:, None], y * sw, rcond=None)[0]
        residual = y - A @ new
        scale = np.median(np.abs(residual - np.median(residual))) / 0.6745
        u = residual / (c * max(scale, 1e-12))
        w = np.where(np.abs(u) < 1.0, (1.0 - u ** 2) ** 2, 0.0)
        if np.allclose(new, coef, rtol=1e-10, atol=1e-12):
            break
        coef = new
    return float(coef[0]), float(coef[1])


def correlation(samples: Sequence[dict[str, Any]]) -> dict[str, Any]:
    from scipy import stats

    x = np.array([s["predicted"] for s in samples], dtype=float)
    y = np.array([s["objective"] for s in samples], dtype=float)
    out: dict[str, Any] = {"n": len(x), "n_distinct": len({s["key"] for s in samples})}
    if len(x) < 3:
        return out
    ratio = x / y
    slope, intercept = robust_line(x, y)
    out.update({"pearson_r": float(stats.pearsonr(x, y)[0]), "spearman_rho": float(stats.spearmanr(x, y)[0]),
                "ratio_median": float(np.median(ratio)), "ratio_q25": float(np.quantile(ratio, 0.25)),
                "ratio_q75": float(np.quantile(ratio, 0.75)), "robust_slope": slope,
                "robust_intercept": intercept, "predicted_range": [float(x.min()), float(x.max())],
                "objective_range": [float(y.min()), float(y.max())]})
    return out


def fig_6_11(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Σ predicted vs optimized objective over the feasible anytime solutions of the rubble pfs_dynamic runs."""
    samples = {scene: [a for r in rows if r["scene"] == scene and r["experiment"] == DYNAMIC
                       for a in r["anytime"] if a["objective"] is not None and a["predicted"] is not None]
               for scene in RUBBLE}
    infeasible = sum(not a["feasible"] for r in rows if r["scene"] in RUBBLE and r["experiment"] == DYNAMIC
                     for a in r["anytime"])
    runs = []
    for r in rows:
        if r["scene"] in RUBBLE and r["experiment"] == DYNAMIC:
            run = [a for a in r["anytime"] if a["objective"] is not None and a["predicted"] is not None]
            runs.append({"scene": r["scene"], "seed": r["seed"], **correlation(run)})
    return {"pooled": correlation([s for scene in RUBBLE for s in samples[scene]]),
            **{scene: correlation(samples[scene]) for scene in RUBBLE},
            "runs": runs, "infeasible_sequences": infeasible}


# ------------------------------------------------------------------ report

def _f(value: Any, digits: int = 2) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        return f"{value:.{digits}f}" if abs(value) < 1e4 else f"{value:.0f}"
    return str(value)


def _short(experiment: str, overrides: Sequence[str]) -> str:
    name = {DYNAMIC: "dynamic", BASELINE: "quasi-static", "ch6_dynamic_wide_gap": "dynamic (gap)",
            "ch6_quasistatic_wide_gap": "quasi-static (gap)"}.get(experiment, experiment)
    return name + (f" [{', '.join(overrides)}]" if overrides else "")


def runs_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    lines = ["| scene | seed | planner | status | valid | trans. | palms | anytime (optimized, feasible) | "
             "first sol. (s) | first feasible (s) | feasible kept (s) | feasible online (s) | as run (s) | "
             "objective | Σ predicted |", "|" + "---|" * 15]
    for r in rows:
        feasible = sum(a["feasible"] for a in r["anytime"])
        lines.append(f"| {r['scene']} | {r['seed']} | {_short(r['experiment'], r['overrides'])} | {r['status']} | "
                     f"{_f(r['validation_ok'])} | {r['transitions']} | {r['palm_contacts']} | "
                     f"{r['anytime_found']} ({len(r['anytime'])}, {feasible}) | {_f(r['first_solution_s'])} | "
                     f"{_f(r['first_feasible_s'])} | "
                     f"{_f(r.get('feasible_kept_s'))} | {_f(r.get('feasible_online_s'))} | "
                     f"{_f(r.get('as_run_s'))} | {_f(r.get('objective'), 0)} | {_f(r.get('predicted'), 0)} |")
    return lines


def fig_6_9_table(entries: Sequence[dict[str, Any]]) -> list[str]:
    lines = ["| scene | planner | pairs | trans. | palms | objective | ‖l‖ mean / max (kg m/s) | "
             "‖l̇‖ mean / max (N) | ‖k‖ mean / max (kg m²/s) | ‖k̇‖ mean / max (N m) | "
             "CoP clearance mean / min (mm) | CoP at edge |", "|" + "---|" * 12]
    for e in entries:
        if not e["pairs"]:
            lines.append(f"| {e['scene']} | {_short(e['experiment'], [])} | 0 |" + " – |" * 9)
            continue
        cells = [f"{_f(e[k]['mean'])} / {_f(e[k]['max'])}" for k in ("lmom", "lmom_rate", "amom", "amom_rate")]
        cop = e["cop_clearance"]
        cells.append(f"{_f(cop['mean'] * 1e3, 1)} / {_f(cop['min'] * 1e3, 1)}")
        cells.append(f"{_f(cop['edge_fraction'] * 100, 0)} %")
        lines.append(f"| {e['scene']} | {_short(e['experiment'], [])} | {e['pairs']} | {_f(e['transitions'], 1)} | "
                     f"{_f(e['palm_contacts'], 1)} | {_f(e['objective'], 0)} | " + " | ".join(cells) + " |")
    return lines


def fig_6_11_table(fig: dict[str, Any]) -> list[str]:
    lines = ["| data | n (distinct) | Pearson r | Spearman ρ | ratio Σpred/opt median [IQR] | robust fit opt ≈ a·pred + b |",
             "|---|---|---|---|---|---|"]
    entries = [(name, fig[name]) for name in ("pooled", *RUBBLE)]
    entries += [(f"{run['scene']} seed {run['seed']}", run) for run in fig["runs"]]
    for name, c in entries:
        if "pearson_r" not in c:
            lines.append(f"| {name} | {c['n']} ({c['n_distinct']}) | – | – | – | – |")
            continue
        lines.append(f"| {name} | {c['n']} ({c['n_distinct']}) | {c['pearson_r']:.3f} | {c['spearman_rho']:.3f} | "
                     f"{c['ratio_median']:.2f} [{c['ratio_q25']:.2f}, {c['ratio_q75']:.2f}] | "
                     f"a = {c['robust_slope']:.2f}, b = {c['robust_intercept']:.0f} |")
    lines.append(f"\nInfeasible anytime sequences (excluded): {fig['infeasible_sequences']}.")
    return lines


def markdown(report: dict[str, Any]) -> str:
    a = report["arguments"]
    parts = [f"# Ch. VI §6.7 planners (seeds {a['seeds']}, time limit {a['time_limit']:g} s, "
             f"max sequences {a['max_sequences']}, models {a['models'] or 'shipped'}, check {a['check']})", "",
             "Times in s from the start of `run_plan`; "
             "see the script's docstring for each definition.", "", "## Proposals (pfs_dynamic)", "",
             *proposals_table(report["proposals"]), "", "## Runs", "", *runs_table(report["planners"]),
             "", "## Fig. 6.9: motion of the paired rubble plans (means over seeds)", "",
             *fig_6_9_table(report["fig_6_9"]), "",
             "## Fig. 6.11: Σ predicted transition objectives vs whole-sequence objective", "",
             *fig_6_11_table(report["fig_6_11"]), ""]
    return "\n".join(parts)


def first_feasible(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per scene, the ``pfs_dynamic`` runs' medians of ``first_feasible_s`` and ``feasible_online_s``."""
    out: dict[str, Any] = {}
    for scene in sorted({r["scene"] for r in rows}):
        runs = [r for r in rows if r["scene"] == scene and r["experiment"] == DYNAMIC and not r["overrides"]]
        if runs:
            out[scene] = {key: (float(np.median([r[key] for r in runs])) if all(r[key] is not None for r in runs)
                                else None) for key in ("first_solution_s", "first_feasible_s", "feasible_online_s")}
            out[scene]["seeds"] = [r["seed"] for r in runs]
    return out


def proposals(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per scene, over the ``pfs_dynamic`` runs: found, median first feasible, infeasible share (docstring)."""
    out: dict[str, Any] = {}
    for scene in sorted({r["scene"] for r in rows}):
        runs = [r for r in rows if r["scene"] == scene and r["experiment"] in DYNAMIC_EXPERIMENTS
                and not r["overrides"]]
        if not runs:
            continue
        checked = [a for r in runs for a in r["anytime"] if a["spread"] and a["status"] != "time_limit"]
        times = [r["first_feasible_s"] for r in runs if r["first_feasible_s"] is not None]
        infeasible = sum(not a["feasible"] for a in checked)
        out[scene] = {"runs": len(runs), "found": sum(r["status"] == "success" and r["validation_ok"] for r in runs),
                      "invalid": sum(r["status"] == "success" and not r["validation_ok"] for r in runs),
                      "first_feasible_s": float(np.median(times)) if times else None,
                      "first_feasible_runs": len(times),
                      "first_solution_s": _median([r["first_solution_s"] for r in runs]),
                      "anytime": sum(r["anytime_found"] for r in runs), "checked": len(checked),
                      "infeasible": infeasible, "infeasible_share": infeasible / len(checked) if checked else None,
                      "rejected_before_first": sum(r["rejected_before_first"] or 0 for r in runs),
                      "dynamics_rejections": _median([(r["rejections"] or {}).get("dynamics", 0) for r in runs])}
    return out


def _median(values: Sequence[float | None]) -> float | None:
    kept = [v for v in values if v is not None]
    return float(np.median(kept)) if kept else None


def proposals_table(summary: dict[str, Any]) -> list[str]:
    lines = ["| scene | found (valid) / runs | median first feasible (s) [runs] | median first solution (s) | "
             "anytime found | checked | infeasible share | certified infeasible before first feasible | "
             "median edges rejected by `dynamics` |", "|" + "---|" * 9]
    for scene, e in summary.items():
        share = "–" if e["infeasible_share"] is None else f"{100 * e['infeasible_share']:.0f} % ({e['infeasible']})"
        lines.append(f"| {scene} | {e['found']} / {e['runs']} | {_f(e['first_feasible_s'])} "
                     f"[{e['first_feasible_runs']}] | {_f(e['first_solution_s'])} | {e['anytime']} | "
                     f"{e['checked']} | {share} | {e['rejected_before_first']} | {_f(e['dynamics_rejections'], 0)} |")
    return lines


def _public(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows for the JSON: sequence keys (process-specific hashes) dropped."""
    return [{**r, "anytime": [{k: v for k, v in a.items() if k != "key"} for a in r["anytime"]]} for r in rows]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2, help="rubble_field / rubble_corridor seeds 0..S-1")
    parser.add_argument("--time-limit", type=float, default=30.0, help="planner time limit (s)")
    parser.add_argument("--max-sequences", type=int, default=40,
                        help="anytime solutions optimized per run (evenly spread; 0: all)")
    parser.add_argument("--scenes", nargs="*", default=None, help="only the cases on these scenes")
    parser.add_argument("--markdown", type=Path, default=None, help="also write the tables to this file")
    parser.add_argument("--models", type=Path, default=None,
                        help="models folder for the pfs_dynamic runs (default: the shipped models)")
    parser.add_argument("--dynamic-only", action="store_true", help="skip the quasi-static baselines")
    parser.add_argument("--gap-seeds", type=int, default=1, help="wide_gap seeds 0..N-1")
    parser.add_argument("--check", choices=("solve", "certify"), default="solve",
                        help="how each anytime sequence is decided: the whole SCP or one convex solve")
    args = parser.parse_args()
    started = time.perf_counter()
    rows = bench_planners(args)
    report: dict[str, Any] = {
        "machine": {"python": platform.python_version(), "processor": platform.processor(),
                    "machine": platform.machine()},
        "arguments": {"seeds": args.seeds, "time_limit": args.time_limit, "max_sequences": args.max_sequences,
                      "models": str(args.models) if args.models else None, "gap_seeds": args.gap_seeds,
                      "dynamic_only": args.dynamic_only, "check": args.check, "scenes": args.scenes},
        "first_feasible": first_feasible(rows), "proposals": proposals(rows), "fig_6_9": fig_6_9(rows), "fig_6_11": fig_6_11(rows),
        "planners": _public(rows),
        "total_s": time.perf_counter() - started}
    if args.markdown is not None:
        args.markdown.write_text(markdown(report))
        log(f"tables -> {args.markdown}")
    json.dump(report, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
