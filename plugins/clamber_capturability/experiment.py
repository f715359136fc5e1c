"""Fig. 7.7: P_success of the distance-only baseline, Swing Phase Discretization and Worst-case CoM (§7.8).

``clamber evaluate fig7_7 [scenes=[..]] [seeds=N] [approaches=[..]] [time_limit=S] [samples=N] [models=DIR]
[out=DIR]`` plans every scene × seed × approach with ``experiment=ch7_capturability`` (the approach
selects the edge cost: ``baseline`` = ``[distance_ch6]``, i.e. w_cap = 0; ``swing`` =
``[distance_ch6, capturability_ch7]``; ``worst_case`` = ``[distance_ch6, capturability_worst_case]``),
validates each plan, evaluates it with :func:`.evaluate.evaluate_plan` (the optimiser as ground truth) and
writes ``results.json`` and ``fig7_7.md`` (mean ± standard deviation over the seeds beside the seed's
numbers) to ``out``. Scenes and seeds default to the preset's ``bench`` block. Each row records the
capturability models (folder, SHA-256 of their metadata and networks) and the 1-minute load average when
its plan started: planning is wall-clock limited, so a loaded machine expands fewer states.
``clamber evaluate fig7_7 results=[A/results.json,B] out=DIR`` only tabulates finished runs together.
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from clamber.app.arguments import Option, parse_arguments

APPROACHES = {
    "baseline": ["edge_cost=[distance_ch6]"],
    "swing": ["edge_cost=[distance_ch6,capturability_ch7]"],
    "worst_case": ["edge_cost=[distance_ch6,capturability_worst_case]"],
}
#: Fig. 7.7 of the dissertation: P_success (%) and failed step–disturbance pairs, per scene and approach
SEED_FIGURES = {
    "narrow_flat": {"baseline": (83.49, 36), "swing": (92.75, 15), "worst_case": (91.37, 18)},
    "rubble_with_wall": {"baseline": (79.83, 89.8), "swing": (95.84, 17.8), "worst_case": (97.14, 11.6)},
    "oil_platform": {"baseline": (91.99, 25), "swing": (100.0, 0), "worst_case": (99.67, 1)},
    "oil_platform_y_wind": {"baseline": (86.02, 45), "swing": (81.54, 61), "worst_case": (86.90, 42)},
}
OPTIONS = {
    "scenes": Option(None, list, nullable=True, help="scene names (default: the preset's bench.scenes)"),
    "seeds": Option(None, int, gt=0, nullable=True, help="seeds 0..N-1 (default: the preset's bench.seeds)"),
    "approaches": Option(list(APPROACHES), list, help="baseline, swing, worst_case"),
    "time_limit": Option(60.0, float, gt=0, help="planning time per plan (s)"),
    "samples": Option(10000, int, gt=0, help="Monte-Carlo runs per plan"),
    "capture_poses": Option(None, int, gt=0, nullable=True, help="most one-step poses tried per pair"),
    "angular_limit": Option(None, float, gt=0, nullable=True,
                            help="also judge captures with a peak |k| bound (kg m^2/s), evaluate.py"),
    "models": Option(None, str, nullable=True, help="capturability model folder (default: shipped)"),
    "overrides": Option([], list, help="further config overrides for every plan, e.g. [max_expansions=500]"),
    "results": Option(None, list, nullable=True,
                      help="only tabulate these results.json files (or their folders) together"),
    "out": Option("fig7_7", str, help="output folder"),
}


def models_identity(folder: str | None) -> dict[str, Any]:
    """Which capturability models a run used: folder, SHA-256 (12 hex) of ``metadata.json`` and of the
    networks ``capture_0.pt`` … ``capture_3.pt`` together, and the training rows the metadata names."""
    from clamber_capturability.model import METADATA, default_models

    path = Path(folder) if folder else default_models("talos")
    metadata = path / METADATA
    networks = hashlib.sha256()
    for file in sorted(path.glob("capture_*.pt")):
        networks.update(file.read_bytes())
    rows = json.loads(metadata.read_text()).get("data", {}).get("rows") if metadata.is_file() else None
    return {"folder": str(path),
            "metadata_sha256": hashlib.sha256(metadata.read_bytes()).hexdigest()[:12] if metadata.is_file() else None,
            "networks_sha256": networks.hexdigest()[:12], "training_rows": rows}


def predicted_p_success(document: dict[str, Any], environment: Any, robot: Any, registry: Any,
                        models: str | None) -> dict[str, float]:
    """The plan's Eq. 7.6 P_success = Π P_success(ε_k) as each estimator prices it (Eq. 7.4 ``swing``,
    Eq. 7.5 ``worst_case``; §7.8's settings, the networks of ``models``), whatever planner made it: a
    baseline plan priced above an aware planner's own plan means that planner's search had not reached it."""
    from clamber.formats.plan_reader import plan_stances
    from clamber.interfaces import PlanningContext
    from clamber.model.types import Action, ActionType, Stance, State, Transition
    from clamber_capturability.cost import CapturabilityCost, CapturabilityCostConfig

    stances = [Stance(contacts) for contacts in plan_stances(document)]
    transitions = [Transition(State(stances[k]), Action(str(t["end_effector"]), ActionType(t["type"])),
                              State(stances[k + 1], str(t["end_effector"])))
                   for k, t in enumerate(document.get("transitions", []))]
    context = PlanningContext(environment, robot, 0, strategies=registry)
    options = {"models": models} if models else {}
    out = {}
    for estimator in ("swing", "worst_case"):
        cost = CapturabilityCost(CapturabilityCostConfig(estimator=estimator, model_options=options), context)
        out[estimator] = float(np.prod(cost.p_success(transitions))) if transitions else 1.0
    return out


def run(scenes: Sequence[str], seeds: int, approaches: Sequence[str], time_limit: float, samples: int,
        capture_poses: int | None, models: str | None, out: Path,
        angular_limit: float | None = None, overrides: Sequence[str] = ()) -> list[dict[str, Any]]:
    """Plan and evaluate every scene × seed × approach; one row per plan (``overrides``: further config
    overrides for every plan)."""
    from clamber.app.cli import compose, run_plan
    from clamber.formats.plan_reader import plan_environment
    from clamber.model.robot import load_robot
    from clamber_capturability.evaluate import evaluate_plan

    rows = []
    robot = load_robot("talos")
    models_used = models_identity(models)
    for scene in scenes:
        for seed in range(seeds):
            for approach in approaches:
                path = out / f"{scene}_{approach}_{seed}.json"
                config = ["experiment=ch7_capturability", f"env={scene}", f"seed={seed}",
                          f"time_limit={time_limit}", "progress=false", f"out={path}", "plot=null",
                          *APPROACHES[approach], *overrides]
                if models and approach != "baseline":
                    config.append(f"+edge_cost.capturability.model_options.models={models}")
                cfg, registry = compose(config)
                load = os.getloadavg()[0]
                status, document = run_plan(cfg, registry, quiet=True)
                row: dict[str, Any] = {"scene": scene, "seed": seed, "approach": approach, "plan": str(path),
                                       "status": document["status"], "validation": document["stats"]["validation"],
                                       "steps": len(document["transitions"]),
                                       "first_s": document["solutions"][0]["time_s"] if document["solutions"] else None,
                                       "best_s": document["solutions"][-1]["time_s"] if document["solutions"] else None,
                                       "predicted": document["stats"].get("capturability", {}).get("p_success"),
                                       "expansions": document["stats"].get("expansions"),
                                       "load": round(load, 2), "time_limit": time_limit,
                                       "models": None if approach == "baseline" else models_used}
                if status == 0:
                    environment = plan_environment(document, str(path))
                    row["priced"] = predicted_p_success(document, environment, robot, registry, models)
                    started = time.monotonic()
                    report = evaluate_plan(document, environment, robot, samples=samples,
                                           seed=seed, capture_poses=capture_poses, angular_limit=angular_limit,
                                           registry=registry)
                    row.update(p_success=report["p_success"], monte_carlo=report["monte_carlo"],
                               pairs=report["pairs"], failed=len(report["failed_pairs"]),
                               failed_pairs=report["failed_pairs"],
                               evaluation_s=time.monotonic() - started)
                    if "bounded" in report:
                        b = report["bounded"]
                        row["bounded"] = {"angular_limit": b["angular_limit"], "p_success": b["p_success"],
                                          "pairs": b["pairs"], "failed": len(b["failed_pairs"])}
                rows.append(row)
                (out / "results.json").write_text(json.dumps(rows, indent=1) + "\n")   # after every plan
                print(f"fig7_7: {scene} seed {seed} {approach}: {row['status']}, {row['steps']} steps, "
                      f"P_success {row.get('p_success')}", file=sys.stderr, flush=True)
    return rows


def _stat(values: Sequence[float], scale: float = 1.0, digits: int = 2) -> str:
    """``mean ± std`` (population) of ``values`` times ``scale``; the value alone for one, ``–`` for none."""
    if not values:
        return "–"
    a = np.asarray(values, dtype=float) * scale
    return f"{a.mean():.{digits}f} ± {a.std():.{digits}f}" if len(a) > 1 else f"{a[0]:.{digits}f}"


def table(rows: Sequence[dict[str, Any]]) -> str:
    """The Fig. 7.7 table (markdown): ours (mean ± std over the seeds) beside the seed's.

    Columns: plans evaluated / planned, steps, the exact P_success and the Monte-Carlo one, the failed
    step–disturbance pairs (swing / double support) out of all pairs, the peak-‖k‖-bounded verdict where
    the rows have one, first / best solution time, expansions, the planner's own Eq. 7.6 prediction, the
    plan as both estimators price it (:func:`predicted_p_success`, baseline plans too), and the seed's
    P_success and failed pairs.
    """
    bounded_any = any("bounded" in r for r in rows)
    head = ["scene", "approach", "plans", "steps", "P_success (%)", "Monte Carlo P_success (%)",
            "failed pairs (swing / DS) of pairs"]
    if bounded_any:
        head += ["P_success, peak ‖k‖ bounded (%)", "failed pairs, bounded"]
    head += ["first / best solution (s)", "expansions", "predicted P_success (%)",
             "priced by swing / worst case (%)", "seed: P_success (%)",
             "seed: failed pairs"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    keys = sorted({(r["scene"], r["approach"]) for r in rows},
                  key=lambda k: (list(SEED_FIGURES).index(k[0]) if k[0] in SEED_FIGURES else 99,
                                 list(APPROACHES).index(k[1]) if k[1] in APPROACHES else 99))
    for scene, approach in keys:
        mine = [r for r in rows if r["scene"] == scene and r["approach"] == approach]
        done = [r for r in mine if "p_success" in r]
        failed = (f"{_stat([r['failed'] for r in done], digits=1)} "
                  f"({_stat([r['pairs']['swing']['failed'] for r in done], digits=1)} / "
                  f"{_stat([r['pairs']['double_support']['failed'] for r in done], digits=1)}) of "
                  f"{_stat([sum(c['total'] for c in r['pairs'].values()) for r in done], digits=0)}") if done else "–"
        cells = [scene, approach, f"{len(done)}/{len(mine)}", _stat([r["steps"] for r in done], digits=1),
                 _stat([r["p_success"] for r in done], 100.0),
                 _stat([r["monte_carlo"]["p_success"] for r in done], 100.0), failed]
        if bounded_any:
            bounded = [r["bounded"] for r in done if "bounded" in r]
            cells += [_stat([b["p_success"] for b in bounded], 100.0), _stat([b["failed"] for b in bounded], digits=1)]
        seed = SEED_FIGURES.get(scene, {}).get(approach)
        cells += [f"{_stat([r['first_s'] for r in done])} / {_stat([r['best_s'] for r in done])}",
                  _stat([r["expansions"] for r in done if r.get("expansions") is not None], digits=0),
                  _stat([r["predicted"] for r in done if r.get("predicted") is not None], 100.0),
                  f"{_stat([r['priced']['swing'] for r in done if 'priced' in r], 100.0)} / "
                  f"{_stat([r['priced']['worst_case'] for r in done if 'priced' in r], 100.0)}",
                  str(seed[0]) if seed else "–", str(seed[1]) if seed else "–"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def load_results(paths: Sequence[str]) -> list[dict[str, Any]]:
    """The rows of finished runs: each path a ``results.json`` or a folder holding one."""
    from clamber.errors import InputError

    rows: list[dict[str, Any]] = []
    for item in paths:
        path = Path(str(item))
        path = path / "results.json" if path.is_dir() else path
        if not path.is_file():
            raise InputError(f"evaluate fig7_7: results: no file {path}")
        try:
            rows.extend(json.loads(path.read_text()))
        except json.JSONDecodeError as exc:
            raise InputError(f"evaluate fig7_7: results: {path} is not valid JSON ({exc.msg})") from exc
    return rows


def main(argv: Sequence[str]) -> int:
    """Fig. 7.7: plan and evaluate the baseline and both capturability estimators on the Ch. VII scenes."""
    from clamber.app.cli import compose

    args = parse_arguments(argv, OPTIONS, command="evaluate fig7_7")
    o = args.options
    out = Path(o["out"])
    if o["results"]:
        text = table(load_results(o["results"]))
        out.mkdir(parents=True, exist_ok=True)
        (out / "fig7_7.md").write_text(text)
        print(text)
        return 0
    cfg, _ = compose(["experiment=ch7_capturability"])
    scenes = [str(s) for s in (o["scenes"] or cfg.bench.scenes)]
    seeds = int(o["seeds"] or cfg.bench.seeds)
    unknown = [a for a in o["approaches"] if a not in APPROACHES]
    if unknown:
        from clamber.errors import InputError

        raise InputError(f"evaluate fig7_7: approaches: unknown {unknown[0]!r}; available: {list(APPROACHES)}")
    out.mkdir(parents=True, exist_ok=True)
    rows = run(scenes, seeds, o["approaches"], o["time_limit"], o["samples"], o["capture_poses"], o["models"], out,
               o["angular_limit"], [str(x) for x in o["overrides"]])
    (out / "results.json").write_text(json.dumps(rows, indent=1) + "\n")
    text = table(rows)
    (out / "fig7_7.md").write_text(text)
    print(text)
    return 0


__all__ = ["APPROACHES", "SEED_FIGURES", "load_results", "main", "models_identity", "predicted_p_success", "run",
           "table"]
