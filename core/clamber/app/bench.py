"""``clamber bench``: the planning benchmark over builtin scenes and seeds (a benchmark, not a test).

Usage::

    clamber bench [scenes=[flat,rubble_corridor,...]] [seeds=5] [time_limit=10] [out_dir=bench-results]
                  [keep_plans=false] [warmup=true] [<any plan override, e.g. heuristic=... search.epsilon=0.1>]

For each (scene, seed) the plan config is composed exactly as ``clamber plan``
would compose it from the plan overrides plus ``env=<scene> seed=<seed>
out=<tmp> plot=null progress=false`` and run through :func:`clamber.app.cli.run_plan`
(plan, plan document, independent validation). One line per run goes to stderr;
``<out_dir>/results.json``, ``results.md`` (rewritten after every run, so an
interrupted benchmark keeps what it measured) and ``results.png`` are written.
See docs/benchmarks.md for the fields and the figure.

Bench-only keys: ``scenes`` (a name, a list, or ``all``; default: every builtin
scene except the Ch. VII disturbance scenes), ``seeds`` (a positive int N for
seeds 0..N-1, or an explicit list of non-negative ints), ``out_dir``,
``keep_plans`` (keep each plan file as ``<out_dir>/plans/<scene>-<seed>.json``)
and ``warmup`` (one short unrecorded plan first, so that import and first-call
costs do not land on the first scene). An experiment's ``bench.variants``
(:mod:`clamber.app.bench_variants`: named sets of plan overrides) are all run
side by side with a Table 5.1-style summary; ``bench.select=[a,b]`` runs only
those (a plan override, so ``-m`` sweeps it). ``time_limit`` defaults to 10 s here
(30 s in ``clamber plan``). ``env``, ``seed``, ``out``, ``plot`` and
``progress`` are set by the benchmark and may not be given.
"""
from __future__ import annotations

import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Sequence

from clamber.app.arguments import override_key, parse_overrides, split_positional
from clamber.app.bench_variants import Variant, parse_variants, segment_counts, variant_markdown, variant_rows
from clamber.app.cli import run_plan
from clamber.formats.plan import write_atomic
from clamber.errors import InputError

BENCH_KEYS = ("scenes", "seeds", "out_dir", "keep_plans", "warmup")
#: plan keys the benchmark sets itself, with the bench key to use instead
RESERVED = {"env": "scenes=", "seed": "seeds=", "out": "out_dir=", "plot": None, "progress": None}
#: the Ch. VII scenes are about disturbances (dynamic balance): left out of the default set
CHAPTER_VII_PREFIX = "Ch. VII"
DEFAULT_SEEDS = 5
DEFAULT_TIME_LIMIT = 10.0
DEFAULT_OUT_DIR = "bench-results"
HANDS = ("left_hand", "right_hand")

#: The targets of the project issue, evaluated when their scene was run (docs/benchmarks.md).
TARGETS = (
    {"scene": "flat", "what": "median time to first valid plan <= 1 s", "metric": "median_time_to_first_all_s",
     "max": 1.0, "seeds": None, "time_limit": None},
    {"scene": "rubble_corridor", "what": "median time to first valid plan <= 10 s",
     "metric": "median_time_to_first_all_s", "max": 10.0, "seeds": None, "time_limit": None},
    {"scene": "random_surfaces", "what": ">= 90 % success on 20 seeds within 60 s", "metric": "success_by_60s",
     "min": 0.9, "seeds": 20, "time_limit": 60.0},
)


# --------------------------------------------------------------------------- arguments

def default_scenes() -> list[str]:
    from clamber.scenes import list_scenes

    return [s.name for s in list_scenes() if not s.chapter.startswith(CHAPTER_VII_PREFIX)]


def _scene_list(value: Any) -> list[str]:
    from clamber.scenes import SCENES

    if value == "all":
        return list(SCENES)
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise InputError(f"scenes must be a scene name or a non-empty list of names, got {value!r}")
    unknown = [n for n in names if n not in SCENES]
    if unknown:
        raise InputError(f"scenes: unknown scene {unknown[0]!r}; available: {', '.join(SCENES)} (or all)")
    if len(set(names)) != len(names):
        raise InputError(f"scenes: {names} names a scene twice")
    return list(names)


def _seed_list(value: Any) -> list[int]:
    def is_int(v: Any) -> bool:
        return isinstance(v, int) and not isinstance(v, bool)

    if is_int(value):
        if value <= 0:
            raise InputError(f"seeds must be a positive int (seeds 0..N-1) or a list of seeds, got {value!r}")
        return list(range(value))
    if isinstance(value, list) and value and all(is_int(v) and v >= 0 for v in value):
        if len(set(value)) != len(value):
            raise InputError(f"seeds: {value} names a seed twice")
        return list(value)
    raise InputError(f"seeds must be a positive int (seeds 0..N-1) or a list of non-negative ints, got {value!r}")


def _flag(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise InputError(f"{key} must be true or false, got {value!r}")
    return value


def parse_args(argv: Sequence[str]) -> tuple[dict[str, Any], list[str]]:
    """Split ``argv`` into the bench options and the plan overrides (Hydra override grammar)."""
    plain, _ = split_positional(argv)
    for item in [*plain, *(a for a in argv if a.startswith("-"))]:
        raise InputError(f"bench: unexpected argument {item!r}; arguments are key=value overrides "
                         "(see docs/benchmarks.md)")
    parsed = parse_overrides(argv, "bench")
    options: dict[str, Any] = {"scenes": None, "seeds": DEFAULT_SEEDS, "out_dir": DEFAULT_OUT_DIR,
                               "keep_plans": False, "warmup": True}
    plan_overrides: list[str] = []
    seen: set[str] = set()
    for override in parsed:
        key = override.key_or_group.lstrip("~+")
        if override.is_sweep_override():
            raise InputError(f"bench: {override.input_line!r} is a sweep; give one value per key "
                             "(scenes= and seeds= take lists)")
        if key in seen:
            raise InputError(f"bench: {key} given twice")
        seen.add(key)
        if key in BENCH_KEYS:
            options[key] = override.value()
        elif key in RESERVED:
            instead = RESERVED[key]
            raise InputError(f"bench: {key}= is set by the benchmark" + (f"; use {instead}" if instead else ""))
        else:
            plan_overrides.append(override.input_line)
    options["plan_overrides"] = list(plan_overrides)  # as given, for the record
    composed = "experiment" in seen or any(key.startswith("bench.") for key in seen)
    preset = experiment_preset(plan_overrides) if composed else {}
    if "time_limit" not in seen and not preset:
        plan_overrides.append(f"time_limit={DEFAULT_TIME_LIMIT}")
    if options["scenes"] is None and preset.get("scenes") is not None:
        options["scenes"] = preset["scenes"]
    if "seeds" not in seen and preset.get("seeds") is not None:
        options["seeds"] = preset["seeds"]
    options["scenes"] = default_scenes() if options["scenes"] is None else _scene_list(options["scenes"])
    options["seeds"] = _seed_list(options["seeds"])
    if not isinstance(options["out_dir"], str) or not options["out_dir"]:
        raise InputError(f"out_dir must be a folder path, got {options['out_dir']!r}")
    options["keep_plans"] = _flag("keep_plans", options["keep_plans"])
    options["warmup"] = _flag("warmup", options["warmup"])
    options["variants"] = parse_variants(preset.get("variants"), preset.get("select"))
    return options, plan_overrides


def experiment_preset(plan_overrides: Sequence[str]) -> dict[str, Any]:
    """The ``bench`` block (scenes, seeds) of the experiment selected in ``plan_overrides``."""
    from omegaconf import OmegaConf

    from clamber.app.cli import compose

    cfg, _ = compose(list(plan_overrides))
    preset = OmegaConf.to_container(cfg.bench, resolve=True) if "bench" in cfg else {}
    return preset or {"scenes": None, "seeds": None}  # type: ignore[return-value]


# --------------------------------------------------------------------------- one run

def _compose_run(plan_overrides: Sequence[str], scene: str, seed: int, out: Path,
                 **extra: Any):  # type: ignore[no-untyped-def]
    """``clamber.app.cli.compose`` of the plan overrides for one (scene, seed), without picture or progress."""
    from clamber.app.cli import compose

    quoted = str(out).replace("\\", "\\\\").replace("'", "\\'")
    fixed = [f"env={scene}", f"seed={seed}", f"out='{quoted}'", "plot=null", "progress=false"]
    fixed += [f"{k}={v}" for k, v in extra.items()]
    return compose([*plan_overrides, *fixed])


def _finite(value: Any) -> float | None:
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


def record_of(scene: str, seed: int, code: int, document: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """The benchmark record of one plan document (see docs/benchmarks.md)."""
    stats = document.get("stats", {})
    solutions = document.get("solutions", [])
    transitions = document.get("transitions", [])
    validation = stats.get("validation")
    planned = document.get("status") == "success"
    success = code == 0 and planned and validation == "passed"
    return {
        "scene": scene, "seed": seed, "success": success, "status": document.get("status"),
        "validation": "passed" if validation == "passed" else validation,
        "message": document.get("message", ""),
        "time_to_first_s": _finite(solutions[0]["time_s"]) if solutions else None,
        "time_to_best_s": _finite(solutions[-1]["time_s"]) if solutions else None,
        "first_cost": _finite(solutions[0]["cost"]) if solutions else None,
        "best_cost": _finite(solutions[-1]["cost"]) if solutions else None,
        "solutions": [[_finite(s["time_s"]), _finite(s["cost"])] for s in solutions],
        "steps": len(transitions) if planned else None,
        "palm_contacts": sum(1 for t in transitions if t["end_effector"] in HANDS and t["type"] in ("add", "move"))
        if planned else None,
        "planning_time_s": _finite(stats.get("planning_time_s")),
        "expansions": stats.get("expansions"),
        "generated": stats.get("generated"),
        "expansions_per_s": _finite(stats.get("expansions_per_s")),
        "rejections": dict(stats.get("rejections", {})),
        "end_reason": stats.get("end_reason"),
        "segments": segment_counts(document),
        "wall_s": round(wall_s, 4),
        "error": None,
    }


def error_record(scene: str, seed: int, exc: BaseException, wall_s: float) -> dict[str, Any]:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return {"scene": scene, "seed": seed, "success": False, "status": "error", "validation": None,
            "message": text, "time_to_first_s": None, "time_to_best_s": None, "first_cost": None,
            "best_cost": None, "solutions": [], "steps": None, "palm_contacts": None, "planning_time_s": None,
            "expansions": None, "generated": None, "expansions_per_s": None, "rejections": {},
            "end_reason": None, "segments": None, "wall_s": round(wall_s, 4), "error": text}


def _progress_line(index: int, total: int, record: dict[str, Any]) -> str:
    def num(value: Any, fmt: str) -> str:
        return "-" if value is None else format(value, fmt)

    head = f"clamber bench: [{index}/{total}] {group_of(record)} seed {record['seed']}: "
    if record["error"]:
        return head + f"ERROR {record['error'][:200]}"
    verdict = "success" if record["success"] else (
        "INVALID" if record["status"] == "success" else record["status"])
    return head + (f"{verdict}  first {num(record['time_to_first_s'], '.2f')} s  "
                   f"best {num(record['time_to_best_s'], '.2f')} s  cost {num(record['best_cost'], '.2f')}  "
                   f"steps {num(record['steps'], 'd')}  palms {num(record['palm_contacts'], 'd')}  "
                   f"{num(record['expansions'], 'd')} exp ({num(record['expansions_per_s'], '.0f')}/s)  "
                   f"end {record['end_reason']}  [{record['wall_s']:.1f} s]")


# --------------------------------------------------------------------------- aggregates

def _median(values: Sequence[float]) -> float | None:
    return float(statistics.median(values)) if values else None


def _mean(values: Sequence[float]) -> float | None:
    return float(statistics.fmean(values)) if values else None


def first_times(records: Sequence[dict[str, Any]]) -> list[float]:
    """Time to first solution of each run, ``inf`` for a run that did not succeed."""
    return [r["time_to_first_s"] if r["success"] and r["time_to_first_s"] is not None else math.inf
            for r in records]


def aggregate(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per-scene aggregates; medians and means over the successful runs unless named ``_all``."""
    solved = [r for r in records if r["success"]]
    rejections: Counter[str] = Counter()
    for r in records:
        rejections.update(r["rejections"])
    all_median = statistics.median(first_times(records)) if records else math.inf

    def over_solved(key: str) -> list[float]:
        return [r[key] for r in solved if r[key] is not None]

    return {
        "runs": len(records), "successes": len(solved),
        "success_rate": len(solved) / len(records) if records else None,
        "median_time_to_first_s": _median(over_solved("time_to_first_s")),
        "mean_time_to_first_s": _mean(over_solved("time_to_first_s")),
        "median_time_to_first_all_s": float(all_median) if math.isfinite(all_median) else None,
        "median_time_to_best_s": _median(over_solved("time_to_best_s")),
        "median_first_cost": _median(over_solved("first_cost")),
        "median_best_cost": _median(over_solved("best_cost")),
        "median_steps": _median(over_solved("steps")),
        "median_palm_contacts": _median(over_solved("palm_contacts")),
        "median_expansions": _median([r["expansions"] for r in records if r["expansions"] is not None]),
        "median_expansions_per_s": _median([r["expansions_per_s"] for r in records
                                            if r["expansions_per_s"] is not None]),
        "rejections": dict(rejections.most_common()),
        "end_reasons": dict(Counter(str(r["end_reason"]) for r in records if not r["error"]).most_common()),
        "errors": sum(1 for r in records if r["error"]),
        "invalid": sum(1 for r in records if r["status"] == "success" and r["validation"] != "passed"),
    }


def evaluate_targets(scenes: dict[str, dict[str, Any]], records: Sequence[dict[str, Any]], seeds: int,
                     time_limit: float) -> list[dict[str, Any]]:
    """The issue's targets whose scene was run: value, met, and whether the run matched their conditions."""
    results = []
    for target in TARGETS:
        if target["scene"] not in scenes:
            continue
        agg = scenes[target["scene"]]
        if target["metric"] == "success_by_60s":
            times = first_times([r for r in records if r["scene"] == target["scene"]])
            value: float | None = sum(t <= 60.0 for t in times) / len(times)
            met = value >= target["min"]
        else:
            value = agg[target["metric"]]
            met = value is not None and value <= target["max"]
        conditions = []
        if target["seeds"] is not None and seeds != target["seeds"]:
            conditions.append(f"{seeds} seeds instead of {target['seeds']}")
        if target["time_limit"] is not None and time_limit < target["time_limit"]:
            conditions.append(f"time_limit {time_limit:g} s < {target['time_limit']:g} s (a lower bound)")
        results.append({"scene": target["scene"], "target": target["what"], "value": value, "met": met,
                        "conditions_differ": "; ".join(conditions) or None})
    return results


def machine_info() -> dict[str, Any]:
    import numpy

    import clamber

    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    return {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor() or platform.machine(), "cpu_count": os.cpu_count(),
            "usable_cpus": usable, "python": platform.python_version(),
            "implementation": platform.python_implementation(), "numpy": numpy.__version__,
            "clamber": clamber.__version__, "hostname": platform.node()}


# --------------------------------------------------------------------------- outputs

def _fmt(value: Any, fmt: str = ".2f") -> str:
    if value is None:
        return "–"
    if isinstance(value, float) and fmt.endswith("%"):
        return format(value, fmt)
    return format(value, fmt) if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def _top_rejections(rejections: dict[str, int], n: int = 3) -> str:
    total = sum(rejections.values())
    if not total:
        return "–"
    top = sorted(rejections.items(), key=lambda kv: -kv[1])[:n]
    return ", ".join(f"{k} {100 * v / total:.0f} %" for k, v in top)


def markdown(results: dict[str, Any]) -> str:
    bench = results["bench"]
    lines = [f"# clamber bench — {results['started_at']}", "",
             f"{len(bench['scenes'])} scene(s) × {len(bench['seeds'])} seed(s), time limit "
             f"{bench['time_limit']:g} s, plan overrides: `{' '.join(bench['plan_overrides']) or '(none)'}`; "
             f"{results['machine']['processor']}, {results['machine']['usable_cpus']} usable CPUs, "
             f"Python {results['machine']['python']}." + (" **Interrupted.**" if results["interrupted"] else ""),
             "", "Times to first/best are the planning clock (strategy set-up and search); medians over "
             "the successful runs, *first (all)* counts a failed run as ∞.", "",
             "## Summary", "",
             "| scene | success | first (s), median | first (all) | mean first (s) | best (s) | best cost "
             "| steps | palms | exp/s | top rejections |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for scene, agg in results["scenes"].items():
        rate = agg["success_rate"]
        all_runs = "∞" if agg["median_time_to_first_all_s"] is None else _fmt(agg["median_time_to_first_all_s"])
        lines.append(
            f"| {scene} | {agg['successes']}/{agg['runs']} ({_fmt(rate, '.0%') if rate is not None else '–'}) "
            f"| {_fmt(agg['median_time_to_first_s'])} | {all_runs} "
            f"| {_fmt(agg['mean_time_to_first_s'])} | {_fmt(agg['median_time_to_best_s'])} "
            f"| {_fmt(agg['median_best_cost'])} | {_fmt(agg['median_steps'], 'g')} "
            f"| {_fmt(agg['median_palm_contacts'], 'g')} | {_fmt(agg['median_expansions_per_s'], '.0f')} "
            f"| {_top_rejections(agg['rejections'])} |")
    if results.get("variants_table"):
        lines += ["", "## Variants (Table 5.1's columns: means over the successful runs)", "",
                  variant_markdown(results["variants_table"]).rstrip("\n")]
    if results["targets"]:
        lines += ["", "## Targets", "", "| scene | target | value | met | note |", "|---|---|---|---|---|"]
        for t in results["targets"]:
            value = _fmt(t["value"], ".0%") if "success" in t["target"] else _fmt(t["value"])
            lines.append(f"| {t['scene']} | {t['target']} | {value} | {'yes' if t['met'] else 'no'} "
                         f"| {t['conditions_differ'] or ''} |")
    for scene in results["scenes"]:
        lines += ["", f"## {scene}", "",
                  "| seed | result | first (s) | best (s) | first cost | best cost | steps | palms "
                  "| expansions | exp/s | end | rejections |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in (r for r in results["runs"] if group_of(r) == scene):
            result = "success" if r["success"] else ("error" if r["error"] else
                                                     "invalid" if r["status"] == "success" else r["status"])
            rejections = ", ".join(f"{k} {v}" for k, v in sorted(r["rejections"].items(), key=lambda kv: -kv[1]))
            lines.append(f"| {r['seed']} | {result} | {_fmt(r['time_to_first_s'])} | {_fmt(r['time_to_best_s'])} "
                         f"| {_fmt(r['first_cost'])} | {_fmt(r['best_cost'])} | {_fmt(r['steps'], 'd')} "
                         f"| {_fmt(r['palm_contacts'], 'd')} | {_fmt(r['expansions'], 'd')} "
                         f"| {_fmt(r['expansions_per_s'], '.0f')} | {r['end_reason'] or '–'} "
                         f"| {rejections or '–'} |")
        errors = [r for r in results["runs"] if group_of(r) == scene and (r["error"] or
                  (r["status"] == "success" and not r["success"]))]
        for r in errors:
            detail = r["error"] or "; ".join(r["validation"] if isinstance(r["validation"], list) else [])
            lines.append(f"\nseed {r['seed']}: {detail[:500]}")
    return "\n".join(lines) + "\n"


def _best_cost_at(record: dict[str, Any], t: float) -> float | None:
    best = None
    for time_s, cost in record["solutions"]:
        if time_s is not None and time_s <= t and cost is not None:
            best = cost
    return best


def plot_results(results: dict[str, Any], path: Path) -> Path:
    """Success rate against time (all scenes, one axes) and best cost against time (one small axes per scene).

    Planner Arena's figures: the fraction of seeds with a valid plan by time t,
    and, per scene, the best cost so far of each solved seed (thin) with their
    median (thick; over the seeds solved by t).
    """
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    time_limit = float(results["bench"]["time_limit"])
    scenes = list(results["scenes"])
    columns = 1 if len(scenes) <= 1 else 2
    rows = max(1, math.ceil(len(scenes) / columns))
    figure = Figure(figsize=(7.0 + 4.5 * columns, max(5.5, 2.3 * rows)), dpi=100)
    FigureCanvasAgg(figure)
    layout = figure.add_gridspec(rows, 1 + columns, width_ratios=[1.6] + [1.0] * columns)
    success = figure.add_subplot(layout[:, 0])
    grid = np.linspace(0.0, time_limit, 501)
    for number, scene in enumerate(scenes):
        colour = f"C{number % 10}"
        runs = [r for r in results["runs"] if group_of(r) == scene]
        times = np.array(first_times(runs))
        rate = [(times <= t).mean() for t in grid]
        success.step(grid, rate, where="post", color=colour,
                     label=f"{scene} ({int(np.isfinite(times).sum())}/{len(runs)})")
        cost = figure.add_subplot(layout[number // columns, 1 + number % columns])
        solved = [r for r in runs if r["success"]]
        for r in solved:
            points = [(t, c) for t, c in r["solutions"] if t is not None and c is not None]
            if points:
                xs, ys = [p[0] for p in points] + [time_limit], [p[1] for p in points]
                cost.step(xs, ys + ys[-1:], where="post", color=colour, alpha=0.3, linewidth=0.8)
        medians = []
        for t in grid:
            costs = [c for c in (_best_cost_at(r, t) for r in solved) if c is not None]
            medians.append(float(np.median(costs)) if costs else np.nan)
        cost.step(grid, medians, where="post", color=colour, linewidth=2.0)
        cost.set_xlim(0.0, time_limit)
        cost.set_title(f"{scene}: best cost", fontsize="small")
        cost.tick_params(labelsize="x-small")
        cost.grid(True, alpha=0.3)
        if not solved:
            cost.text(0.5, 0.5, "no valid plan", transform=cost.transAxes, ha="center", va="center")
    success.set(xlim=(0.0, time_limit), ylim=(-0.02, 1.02), xlabel="time (s)",
                ylabel="fraction of seeds with a valid plan", title="success rate against time")
    success.grid(True, alpha=0.3)
    if scenes:
        success.legend(loc="lower right", fontsize="small")
    machine = results["machine"]
    figure.suptitle(f"clamber bench: {len(results['bench']['seeds'])} seed(s) per scene, time limit "
                    f"{time_limit:g} s; right: best cost against time (thin: each solved seed, thick: median) "
                    f"— {machine['processor']}, {machine['usable_cpus']} CPUs, Python {machine['python']}",
                    fontsize="medium")
    figure.tight_layout()
    write_atomic(path, lambda stream: figure.savefig(stream, format="png"), binary=True)
    return path


def write_results(results: dict[str, Any], out_dir: Path, picture: bool) -> None:
    text = json.dumps(results, indent=1, allow_nan=False) + "\n"
    write_atomic(out_dir / "results.json", lambda stream: stream.write(text))
    report = markdown(results)
    write_atomic(out_dir / "results.md", lambda stream: stream.write(report))
    if picture:
        plot_results(results, out_dir / "results.png")


# --------------------------------------------------------------------------- the command

def _prepare_out_dir(out_dir: str) -> Path:
    path = Path(out_dir)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"out_dir={out_dir}: cannot create the folder ({exc.strerror})") from None
    if not os.access(path, os.W_OK):
        raise InputError(f"out_dir={out_dir}: not writable")
    return path


def _bench_sweep(argv: Sequence[str]) -> int:
    """``clamber bench -m ...``: one benchmark per combination of the sweep, through Hydra's launcher.

    Each job benchmarks its own overrides (e.g. one heuristic of ``heuristic=glob(*)``) and writes its
    results under ``<job folder>/bench``; ``hydra/launcher=joblib`` runs the jobs on all local cores.
    """
    from clamber.app.sweep import multirun

    def is_bench_key(item: str) -> bool:
        return override_key(item) in BENCH_KEYS

    bench_args = [a for a in argv if is_bench_key(a) and not a.startswith("out_dir=")]
    hydra_args = [a for a in argv if not is_bench_key(a)]

    def job(cfg, registry) -> int:  # type: ignore[no-untyped-def]
        from hydra.core.hydra_config import HydraConfig

        config = HydraConfig.get()
        out_dir = Path(config.runtime.output_dir) / "bench"
        return run_bench([*config.overrides.task, *bench_args, f"out_dir={out_dir}", "warmup=false"])

    return multirun(hydra_args, job)


def run_bench(argv: Sequence[str]) -> int:
    """Run the benchmark; 0 when it ran (whatever the plans' outcomes), 130 when interrupted."""
    if "-m" in argv or "--multirun" in argv:
        return _bench_sweep(argv)
    from omegaconf import OmegaConf

    options, plan_overrides = parse_args(argv)
    scenes, seeds = options["scenes"], options["seeds"]
    variants: list[Variant | None] = list(options["variants"]) or [None]
    with tempfile.TemporaryDirectory(prefix="clamber-bench-") as scratch:
        # Compose (and check: clamber.app.compose.check_config) once up front: a bad plan override or value
        # fails here, before anything runs.
        for variant in variants[1:]:
            _compose_run(_overrides_of(plan_overrides, variant), scenes[0], seeds[0], Path(scratch) / "plan.json")
        cfg, _ = _compose_run(_overrides_of(plan_overrides, variants[0]), scenes[0], seeds[0],
                              Path(scratch) / "plan.json")
        time_limit = cfg.time_limit
        config = OmegaConf.to_container(cfg, resolve=True)
        for key in ("env", "seed", "out"):
            config.pop(key, None)  # type: ignore[union-attr]
        out_dir = _prepare_out_dir(options["out_dir"])
        plans_dir = out_dir / "plans" if options["keep_plans"] else None
        if plans_dir is not None:
            plans_dir.mkdir(exist_ok=True)
        results: dict[str, Any] = {
            "format": "clamber.bench/1",
            "started_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "finished_at": None, "interrupted": False,
            "command": "clamber bench " + " ".join(argv),
            "machine": machine_info(),
            "bench": {"scenes": scenes, "seeds": seeds, "time_limit": float(time_limit),
                      "plan_overrides": options["plan_overrides"],
                      "variants": [{"name": v.name, "overrides": list(v.overrides)} for v in variants if v]},
            "config": config,
            "scenes": {}, "targets": [], "variants_table": [], "runs": [],
        }
        if options["warmup"]:
            unlimited = [o for o in plan_overrides
                         if override_key(o) not in ("time_limit", "max_expansions")]
            warm, registry = _compose_run(_overrides_of(unlimited, variants[0]), scenes[0], seeds[0],
                                          Path(scratch) / "warmup.json",
                                          time_limit=min(1.0, float(time_limit)), max_expansions=20)
            try:
                run_plan(warm, registry, quiet=True)
            except InputError:
                raise
            except Exception as exc:  # not bad input: the real runs will record what goes wrong
                print(f"clamber bench: warm-up failed: {type(exc).__name__}: {exc}", file=sys.stderr)

        total = len(variants) * len(scenes) * len(seeds)
        index = 0
        interrupted = False
        try:
            for variant, scene, seed in ((v, sc, se) for v in variants for sc in scenes for se in seeds):
                index += 1
                prefix = f"{variant.name}-" if variant else ""
                out = (plans_dir or Path(scratch)) / f"{prefix}{scene}-{seed}.json"
                started = time.perf_counter()
                try:
                    run_cfg, registry = _compose_run(_overrides_of(plan_overrides, variant), scene, seed, out)
                    code, document = run_plan(run_cfg, registry, quiet=True)
                    record = record_of(scene, seed, code, document, time.perf_counter() - started)
                except InputError:
                    if not results["runs"]:
                        raise
                    record = error_record(scene, seed, sys.exc_info()[1],  # type: ignore[arg-type]
                                          time.perf_counter() - started)
                except Exception as exc:
                    record = error_record(scene, seed, exc, time.perf_counter() - started)
                if record["end_reason"] == "interrupted":  # Ctrl-C inside the search: not a result
                    raise KeyboardInterrupt
                record["variant"] = variant.name if variant else None
                results["runs"].append(record)
                print(_progress_line(index, total, record), file=sys.stderr, flush=True)
                _update(results, scenes, seeds, float(time_limit), variants)
                write_results(results, out_dir, picture=False)
        except KeyboardInterrupt:
            interrupted = True
            print("clamber bench: interrupted; writing the runs so far", file=sys.stderr)
        results["interrupted"] = interrupted
        results["finished_at"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
        _update(results, scenes, seeds, float(time_limit), variants)
        write_results(results, out_dir, picture=True)
    if results["variants_table"]:
        print(variant_markdown(results["variants_table"]), end="")
    print(f"clamber bench: {len(results['runs'])} runs -> {out_dir / 'results.json'}, {out_dir / 'results.md'}, "
          f"{out_dir / 'results.png'}", file=sys.stderr)
    return 130 if interrupted else 0


def group_of(record: dict[str, Any]) -> str:
    """The summary row of a run: its scene, and its variant where the benchmark runs variants."""
    variant = record.get("variant")
    return record["scene"] if variant is None else f"{record['scene']} · {variant}"


def _overrides_of(plan_overrides: Sequence[str], variant: Variant | None) -> list[str]:
    """The command's plan overrides, then the variant's (a variant's value wins)."""
    return [*plan_overrides, *(variant.overrides if variant else ())]


def _update(results: dict[str, Any], scenes: Sequence[str], seeds: Sequence[int], time_limit: float,
            variants: Sequence[Variant | None] = (None,)) -> None:
    groups = [s if v is None else f"{s} · {v.name}" for v in variants for s in scenes]
    results["scenes"] = {group: aggregate([r for r in results["runs"] if group_of(r) == group])
                         for group in groups if any(group_of(r) == group for r in results["runs"])}
    results["targets"] = evaluate_targets(results["scenes"], results["runs"], len(seeds), time_limit)
    named = [v for v in variants if v is not None]
    results["variants_table"] = variant_rows(results["runs"], named, scenes) if named else []


__all__ = ["run_bench", "parse_args", "aggregate", "record_of", "plot_results", "markdown", "default_scenes"]
