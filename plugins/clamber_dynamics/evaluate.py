"""``clamber evaluate dynamics``: the learned dynamics judged on fresh environments (Ch. VI §6.7.5).

Usage::

    clamber evaluate dynamics data=DIR [models=DIR] [robot=talos] [protocol=test] [threshold=0.5]
                              [bins=10] [out=report.json] [plot=reliability.png]

``data=`` is a ``clamber datagen dynamics`` folder. Under ``protocol=test``
(the default) every shard must be of the test split, made from the reserved
seeds :data:`~clamber_dynamics.datagen.TEST_SEEDS` that no training run may
use, so the figures are on environments the models never saw; a folder made
from training seeds is refused (exit 2, one line). ``protocol=any`` evaluates
any folder (a held-out share of the training environments, say) and says so
in the report.

Per category (Fig. 6.4) the classifier (a transition is *feasible* when its
probability is at least ``threshold``) and the regressor (on the feasible
rows) are scored with :func:`category_metrics`: accuracy and the majority
baseline, balanced accuracy, precision and recall of *infeasible*, ROC AUC
(infeasibility ranked by ``1 - p``), the Brier score, the reliability curve
and its expected calibration error, the mean absolute error of the final CoM
(mm) and velocity (mm/s) per axis, and the objective's median, MAE and
median absolute error. :data:`FLOORS` are the floors of issue #15; the
report marks which each category meets. ``plot=`` draws the reliability
curves (predicted feasibility against the observed share, per category).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from clamber.app.arguments import Option, parse_arguments
from clamber.data import Dataset, open_dataset
from clamber.errors import InputError
from clamber.model.robot import load_robot

from clamber_dynamics.categories import CATEGORIES, DESCRIPTIONS
from clamber_dynamics.datagen import DYNAMICS_DATA, TEST_SEEDS

OPTIONS = {
    "data": Option(None, str, help="data folder of `clamber datagen dynamics split=test seed=9000..9999`"),
    "models": Option(None, str, help="model folder (default: the robot's shipped models)"),
    "robot": Option("talos", str, help="robot the data and models must be for"),
    "protocol": Option("test", str, choices=("test", "any"), help="test: only data of the reserved test seeds"),
    "threshold": Option(0.5, float, gt=0, lt=1, help="a transition is predicted feasible when p >= threshold"),
    "bins": Option(10, int, gt=1, help="bins of the reliability curve"),
    "out": Option(None, str, help="write the report (JSON) here"),
    "plot": Option(None, str, help="draw the reliability curves (PNG) here"),
}

#: the floors of issue #15 (fractions and mm): balanced accuracy, infeasible recall, accuracy over the
#: majority baseline, CoM MAE per axis
FLOORS = {"balanced_accuracy": 0.90, "infeasible_recall": 0.90, "accuracy_over_majority": 0.02, "com_mae_mm": 9.0}


def check_test_split(dataset: Dataset) -> None:
    """Refuse (``InputError``) a folder with a shard not of the test split or not from :data:`TEST_SEEDS`."""
    for _, record in dataset.shards:
        seed, split = int(record["seed"]), record["options"].get("split", "train")
        if split != "test" or seed not in TEST_SEEDS:
            raise InputError(f"evaluate dynamics: {dataset.path} was made with training seeds (seed={seed}, "
                             f"split={split}); the test protocol needs `clamber datagen dynamics split=test "
                             f"seed={TEST_SEEDS.start}..{TEST_SEEDS.stop - 1}` (or protocol=any)")


def roc_auc(score: np.ndarray, positive: np.ndarray) -> float | None:
    """Area under the ROC curve of ``score`` for the ``positive`` rows (Mann–Whitney U, ties halved)."""
    n_pos, n_neg = int(positive.sum()), int((~positive).sum())
    if not n_pos or not n_neg:
        return None
    order = np.argsort(score, kind="mergesort")
    ranks = np.empty(len(score))
    sorted_score = score[order]
    _, first, counts = np.unique(sorted_score, return_index=True, return_counts=True)
    mean_rank = first + 0.5 * (counts - 1) + 1.0          # 1-based average rank of each tie group
    ranks[order] = np.repeat(mean_rank, counts)
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def reliability(p: np.ndarray, feasible: np.ndarray, bins: int) -> tuple[list[dict[str, Any]], float]:
    """Reliability curve (per non-empty bin of ``p``: mean ``p``, observed feasible share, rows) and its ECE."""
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.searchsorted(edges, p, side="right") - 1, 0, bins - 1)
    curve, ece = [], 0.0
    for b in range(bins):
        rows = which == b
        if rows.any():
            predicted, observed = float(p[rows].mean()), float(feasible[rows].mean())
            curve.append({"bin": [float(edges[b]), float(edges[b + 1])], "predicted": predicted,
                          "observed": observed, "rows": int(rows.sum())})
            ece += rows.sum() / len(p) * abs(predicted - observed)
    return curve, float(ece)


def category_metrics(p: np.ndarray, pred: np.ndarray, feasible: np.ndarray, y: np.ndarray, threshold: float = 0.5,
                     bins: int = 10) -> dict[str, Any]:
    """Classifier and regressor metrics of one category (see the module docstring).

    ``p``: predicted feasibility probabilities; ``pred``, ``y``: predicted and
    true outputs (objective, final CoM, final CoM velocity, Fig. 6.5), ``y``
    only meaningful on the feasible rows; ``feasible``: the optimizer's labels.
    """
    feasible = np.asarray(feasible).astype(bool)
    out: dict[str, Any] = {"samples": int(len(p)), "infeasible_samples": int((~feasible).sum()),
                           "feasible_fraction": float(feasible.mean()) if len(p) else None}
    if not len(p):
        return out
    said_feasible = p >= threshold
    infeasible = ~feasible
    out["accuracy"] = float(np.mean(said_feasible == feasible))
    out["majority_baseline"] = float(max(feasible.mean(), infeasible.mean()))
    recall_feasible = float(said_feasible[feasible].mean()) if feasible.any() else None
    recall_infeasible = float((~said_feasible)[infeasible].mean()) if infeasible.any() else None
    out["feasible_recall"], out["infeasible_recall"] = recall_feasible, recall_infeasible
    recalls = [r for r in (recall_feasible, recall_infeasible) if r is not None]
    out["balanced_accuracy"] = float(np.mean(recalls))
    out["infeasible_precision"] = float(infeasible[~said_feasible].mean()) if (~said_feasible).any() else None
    out["roc_auc"] = roc_auc(1.0 - p, infeasible)
    out["brier"] = float(np.mean((p - feasible) ** 2))
    out["reliability"], out["ece"] = reliability(p, feasible.astype(float), bins)
    if feasible.any():
        error = np.abs(pred[feasible] - y[feasible])
        out["com_mae_mm"] = [float(v) for v in 1000.0 * error[:, 1:4].mean(axis=0)]
        out["velocity_mae_mm_s"] = [float(v) for v in 1000.0 * error[:, 4:7].mean(axis=0)]
        out["objective_median"] = float(np.median(y[feasible, 0]))
        out["objective_mae"] = float(error[:, 0].mean())
        out["objective_median_ae"] = float(np.median(error[:, 0]))
    return out


def floors_met(metrics: Mapping[str, Any]) -> dict[str, bool]:
    """Which of :data:`FLOORS` one category's metrics meet (a metric that cannot be computed is not met)."""
    recall, com = metrics.get("infeasible_recall"), metrics.get("com_mae_mm")
    return {"balanced_accuracy": metrics.get("balanced_accuracy", 0.0) >= FLOORS["balanced_accuracy"],
            "infeasible_recall": recall is not None and recall >= FLOORS["infeasible_recall"],
            "accuracy_over_majority": metrics.get("accuracy", 0.0)
            >= metrics.get("majority_baseline", 1.0) + FLOORS["accuracy_over_majority"],
            "com_mae_mm": com is not None and max(com) <= FLOORS["com_mae_mm"]}


def evaluate_models(dataset: Dataset, models: Mapping[int, Any], threshold: float = 0.5,
                    bins: int = 10) -> dict[str, dict[str, Any]]:
    """:func:`category_metrics` and :func:`floors_met` of every category's model on ``dataset``."""
    report: dict[str, dict[str, Any]] = {}
    for c in CATEGORIES:
        arrays = dataset.concatenate([f"x_{c}", f"feasible_{c}", f"y_{c}"])
        x, feasible, y = arrays[f"x_{c}"], arrays[f"feasible_{c}"], arrays[f"y_{c}"]
        p, pred = models[c].predict(x) if len(x) else (np.zeros(0), np.zeros((0, 7)))
        metrics = category_metrics(p, pred, feasible, y, threshold, bins)
        metrics["floors_met"] = floors_met(metrics) if len(x) else {}
        report[str(c)] = {"description": DESCRIPTIONS[c], **metrics}
    return report


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{100.0 * value:.1f}"


def _row(c: str, m: Mapping[str, Any]) -> str:
    com = "/".join(f"{v:.1f}" for v in m["com_mae_mm"]) if "com_mae_mm" in m else "-"
    vel = "/".join(f"{v:.0f}" for v in m["velocity_mae_mm_s"]) if "velocity_mae_mm_s" in m else "-"
    auc = "-" if m.get("roc_auc") is None else f"{m['roc_auc']:.3f}"
    objective = (f"{m['objective_median']:.0f} {m['objective_mae']:.0f} {m['objective_median_ae']:.0f}"
                 if "objective_median" in m else "- - -")
    met = sum(m.get("floors_met", {}).values())
    return (f"{c:>3} {m['samples']:>6} {_percent(m.get('feasible_fraction')):>6} {_percent(m.get('accuracy')):>6} "
            f"{_percent(m.get('majority_baseline')):>6} {_percent(m.get('balanced_accuracy')):>6} "
            f"{_percent(m.get('infeasible_precision')):>6} {_percent(m.get('infeasible_recall')):>6} {auc:>6} "
            f"{m.get('ece', float('nan')):.3f} {com:>15} {vel:>11} {objective:>14} {met}/4")


def plot_reliability(report: Mapping[str, Mapping[str, Any]], path: Path, title: str) -> Path:
    """Reliability curves of every category (predicted feasibility against the observed share)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 5), dpi=100)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(2, 5, i + 1) for i in range(len(CATEGORIES))]
    for ax, c in zip(axes, CATEGORIES):
        curve = report[str(c)].get("reliability", [])
        ax.plot([0, 1], [0, 1], color="0.7", lw=1)
        ax.plot([b["predicted"] for b in curve], [b["observed"] for b in curve], "o-", ms=3)
        ax.set_title(f"category {c} (ECE {report[str(c)].get('ece', float('nan')):.3f})", fontsize=8)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.tick_params(labelsize=7)
    fig.suptitle(title, fontsize=9)
    fig.supxlabel("predicted feasibility", fontsize=8)
    fig.supylabel("observed feasible share", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def main(argv: Sequence[str]) -> int:
    """data=DIR [models=DIR] [protocol=test] [out=report.json] [plot=reliability.png]: metrics per category."""
    from clamber_dynamics.model import default_models
    from clamber_dynamics.networks import load_models

    args = parse_arguments(argv, OPTIONS, command="evaluate dynamics")
    options = args.options
    if options["data"] is None:
        raise InputError("evaluate dynamics: data= is required (a `clamber datagen dynamics split=test` folder)")
    robot = load_robot(str(options["robot"]))
    dataset = open_dataset(Path(str(options["data"])), DYNAMICS_DATA)
    if dataset.options.get("robot") != robot.name:
        raise InputError(f"evaluate dynamics: {dataset.path} holds data for robot "
                         f"{dataset.options.get('robot')!r}, not {robot.name!r}")
    if options["protocol"] == "test":
        check_test_split(dataset)
    folder = Path(str(options["models"])) if options["models"] else default_models(robot.name)
    models = load_models(folder, robot.name)
    report = evaluate_models(dataset, models, float(options["threshold"]), int(options["bins"]))
    seeds = sorted({int(record["seed"]) for _, record in dataset.shards})
    print(f"clamber: evaluate dynamics: models {folder}, data {dataset.path} ({len(dataset.shards)} shards, "
          f"seeds {seeds}, split {dataset.options.get('split', 'train')}, "
          f"sampler {dataset.options.get('sampler', 'walk')}, protocol {options['protocol']})")
    print("cat      n feas%   acc%   maj%  bacc% iprec%  irec%    auc   ece  CoM MAE x/y/z mm"
          "  vel MAE mm/s  obj med/MAE/MdAE floors")
    for c in CATEGORIES:
        print(_row(str(c), report[str(c)]))
    document = {"format": "clamber.dynamics-evaluation/1", "robot": robot.name, "models": str(folder),
                "data": str(dataset.path), "dataset_sha256": dataset.sha256, "seeds": seeds,
                "split": dataset.options.get("split", "train"), "sampler": dataset.options.get("sampler", "walk"),
                "protocol": options["protocol"], "threshold": float(options["threshold"]), "floors": FLOORS,
                "categories": report}
    if options["out"]:
        Path(str(options["out"])).write_text(json.dumps(document, indent=1, sort_keys=True) + "\n")
        print(f"clamber: evaluate dynamics: wrote {options['out']}", file=sys.stderr)
    if options["plot"]:
        written = plot_reliability(report, Path(str(options["plot"])), f"{folder} on {dataset.path}")
        print(f"clamber: evaluate dynamics: wrote {written}", file=sys.stderr)
    return 0
