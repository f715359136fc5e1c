"""``clamber evaluate dynamics``: its metrics, the reserved test seeds, and the shipped models on fresh seeds (#15)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from clamber.app.cli import main as cli
from clamber_dynamics.categories import CATEGORIES
from clamber_dynamics.evaluate import FLOORS, category_metrics, reliability, roc_auc

#: the fresh-seed set of these tests: optimizer labels on environments of a reserved test seed, drawn by
#: the unguided ``wide`` sampler (a guided set would depend on the very models it judges)
FRESH = ["n=200", "shards=2", "seed=9999", "split=test", "sampler=wide", "workers=1"]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):  # type: ignore[no-untyped-def]
    data = tmp_path_factory.mktemp("fresh") / "data"
    assert cli(["datagen", "dynamics", *FRESH, f"out={data}"]) == 0
    return data


def _last_error(capsys) -> str:  # type: ignore[no-untyped-def]
    lines = capsys.readouterr().err.strip().splitlines()
    return lines[-1]


# --- the metrics, on hand-made predictions ---------------------------------------------------------


def test_roc_auc_counts_ordered_pairs_and_halves_ties() -> None:
    score = np.array([0.1, 0.4, 0.35, 0.8])
    positive = np.array([False, False, True, True])
    assert roc_auc(score, positive) == 0.75                       # 3 of the 4 (positive, negative) pairs
    assert roc_auc(np.array([0.5, 0.5, 0.2]), np.array([True, False, False])) == 0.75   # one tie: half a pair
    assert roc_auc(score, np.ones(4, dtype=bool)) is None          # one class only: undefined


def test_reliability_curve_and_expected_calibration_error() -> None:
    p = np.array([0.05, 0.15, 0.95, 0.85, 0.9])
    observed = np.array([0.0, 1.0, 1.0, 1.0, 0.0])
    curve, ece = reliability(p, observed, bins=2)
    assert [(b["rows"], b["observed"]) for b in curve] == [(2, 0.5), (3, 2.0 / 3.0)]
    assert math.isclose(curve[0]["predicted"], 0.1) and math.isclose(curve[1]["predicted"], 0.9)
    assert math.isclose(ece, 0.4 * 0.4 + 0.6 * (0.9 - 2.0 / 3.0))


def test_category_metrics_on_a_hand_made_case() -> None:
    p = np.array([0.9, 0.8, 0.3, 0.6, 0.2])
    feasible = np.array([1, 1, 1, 0, 0])
    y = np.array([[10.0, 0.1, 0.2, 0.9, 0.0, 0.0, 0.0]] * 5)
    pred = y + np.array([[4.0, 0.003, -0.006, 0.009, 0.01, 0.0, -0.02]])
    m = category_metrics(p, pred, feasible, y)
    assert m["accuracy"] == 0.6 and m["majority_baseline"] == 0.6
    assert m["feasible_recall"] == 2.0 / 3.0 and m["infeasible_recall"] == 0.5
    assert math.isclose(m["balanced_accuracy"], (2.0 / 3.0 + 0.5) / 2.0)
    assert m["infeasible_precision"] == 0.5                        # of the rows said infeasible (0.3, 0.2)
    assert math.isclose(m["roc_auc"], 5.0 / 6.0)                   # 1 - p ranks 5 of the 6 pairs right
    assert np.allclose(m["com_mae_mm"], [3.0, 6.0, 9.0]) and np.allclose(m["velocity_mae_mm_s"], [10.0, 0.0, 20.0])
    assert m["objective_median"] == 10.0 and m["objective_mae"] == 4.0 and m["objective_median_ae"] == 4.0


# --- the split: reserved test seeds ----------------------------------------------------------------


def test_datagen_reserves_the_test_seeds(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert cli(["datagen", "dynamics", "n=2", "seed=9000", f"out={tmp_path / 'a'}", "workers=1"]) == 2
    assert _last_error(capsys) == ("clamber: error: datagen dynamics: seed=9000 is reserved for test data "
                                   "(9000..9999); use split=test or another seed")
    assert cli(["datagen", "dynamics", "n=2", "seed=5", "split=test", f"out={tmp_path / 'b'}", "workers=1"]) == 2
    assert _last_error(capsys) == ("clamber: error: datagen dynamics: split=test needs seed= in the reserved "
                                   "test seeds 9000..9999, got seed=5")


def test_training_refuses_test_data(fresh, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert cli(["train", "dynamics", f"data={fresh}", f"out={tmp_path / 'm'}", "epochs=1"]) == 2
    assert _last_error(capsys) == (f"clamber: error: train dynamics: {fresh} is test data (seed=9999, reserved "
                                   f"test seeds 9000..9999); never train on it")
    assert not (tmp_path / "m").exists()


def test_evaluation_refuses_training_seeds_under_the_test_protocol(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    data = tmp_path / "train"
    assert cli(["datagen", "dynamics", "n=3", "shards=1", "seed=7", "sampler=walk", f"out={data}",
                "workers=1"]) == 0
    capsys.readouterr()
    assert cli(["evaluate", "dynamics", f"data={data}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"clamber: error: evaluate dynamics: {data} was made with training seeds (seed=7, split=train); "
                   f"the test protocol needs `clamber datagen dynamics split=test seed=9000..9999` "
                   f"(or protocol=any)"]
    assert cli(["evaluate", "dynamics", f"data={data}", "protocol=any"]) == 0


# --- the command on a fresh-seed set -------------------------------------------------------------------


METRICS = ("accuracy", "majority_baseline", "balanced_accuracy", "infeasible_precision", "infeasible_recall",
           "roc_auc", "brier", "ece", "reliability", "com_mae_mm", "velocity_mae_mm_s", "objective_median",
           "objective_mae", "objective_median_ae", "floors_met")


def test_evaluate_prints_and_writes_every_metric(fresh, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    report, plot = tmp_path / "report.json", tmp_path / "reliability.png"
    capsys.readouterr()
    assert cli(["evaluate", "dynamics", f"data={fresh}", f"out={report}", f"plot={plot}"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "split test, sampler wide, protocol test" in out[0] and "seeds [9999]" in out[0]
    assert out[1].split() == ["cat", "n", "feas%", "acc%", "maj%", "bacc%", "iprec%", "irec%", "auc", "ece", "CoM",
                              "MAE", "x/y/z", "mm", "vel", "MAE", "mm/s", "obj", "med/MAE/MdAE", "floors"]
    assert [line.split()[0] for line in out[2:]] == [str(c) for c in CATEGORIES]
    document = json.loads(report.read_text())
    assert document["protocol"] == "test" and document["seeds"] == [9999] and document["floors"] == FLOORS
    total = 0
    for c in CATEGORIES:
        entry = document["categories"][str(c)]
        total += entry["samples"]
        if entry["samples"] and 0 < entry["infeasible_samples"] < entry["samples"]:
            assert all(key in entry for key in METRICS), c
    assert total == 200
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --- the shipped models on the fresh-seed set -----------------------------------------------------------

#: measured on FRESH (docs/plugins/dynamics.md), per model folder and category: the issue-#15 floors met
#: (balanced accuracy >= 90 %, infeasible recall >= 90 %, accuracy >= majority + 2 points, CoM MAE <= 9 mm per
#: axis), and the measured floors asserted besides (balanced accuracy, infeasible recall, accuracy minus the
#: majority baseline in points). The issue stays open: where accuracy only equals the majority baseline
#: (0.0 points) the category is not above it on this set.
BAL, REC, ACC = "balanced_accuracy", "infeasible_recall", "accuracy_over_majority"
MEETS: dict[str, dict[int, set[str]]] = {
    # the default models (walk data): six of ten categories no better than "always feasible" here
    "talos": {1: set(), 2: set(), 3: {ACC}, 4: {BAL, REC}, 5: {ACC}, 6: {ACC}, 7: {ACC}, 8: set(), 9: set(),
              10: set()},
    # talos/boundary (issue #15: boundary data, class-balanced classifiers, the default models' regressors)
    "talos/boundary": {1: {BAL, REC, ACC}, 2: {ACC}, 3: {BAL, REC, ACC}, 4: {BAL, REC}, 5: {BAL, REC, ACC},
                       6: {ACC}, 7: {BAL, REC, ACC}, 8: {BAL, REC}, 9: set(), 10: {ACC}},
}
MEASURED: dict[str, dict[int, tuple[float, float, float]]] = {
    "talos": {1: (0.86, 0.79, 0.0), 2: (0.70, 0.49, 0.0), 3: (0.87, 0.74, 17.6), 4: (0.96, 0.99, 0.0),
              5: (0.74, 0.49, 19.9), 6: (0.87, 0.74, 23.0), 7: (0.66, 0.33, 8.3), 8: (0.5, 0.0, 0.0),
              9: (0.5, 0.0, 0.0), 10: (0.5, 0.0, 0.0)},
    "talos/boundary": {1: (0.99, 0.99, 6.6), 2: (0.85, 0.74, 7.6), 3: (0.99, 0.99, 23.5), 4: (0.96, 0.99, 0.0),
                       5: (0.99, 0.99, 39.9), 6: (0.87, 0.74, 23.0), 7: (0.99, 0.99, 24.9), 8: (0.96, 0.99, 0.0),
                       9: (0.5, 0.0, 0.0), 10: (0.74, 0.49, 6.6)},
}


@pytest.fixture(scope="module")
def shipped_on_fresh(fresh):  # type: ignore[no-untyped-def]
    from clamber.data import open_dataset
    from clamber_dynamics.datagen import DYNAMICS_DATA
    from clamber_dynamics.evaluate import evaluate_models
    from clamber_dynamics.model import MODELS_DIR
    from clamber_dynamics.networks import load_models

    dataset = open_dataset(fresh, DYNAMICS_DATA)
    return {folder: evaluate_models(dataset, load_models(MODELS_DIR / folder, "talos")) for folder in MEETS}


@pytest.mark.parametrize("folder", sorted(MEETS))
@pytest.mark.parametrize("c", CATEGORIES)
def test_shipped_models_meet_their_floors_on_fresh_seeds(folder: str, c: int, shipped_on_fresh) -> None:  # type: ignore[no-untyped-def]
    """Computed here from optimizer labels on a reserved test seed (never from the models' own metrics.json)."""
    m = shipped_on_fresh[folder][str(c)]
    assert {floor for floor, met in m["floors_met"].items() if met} == MEETS[folder][c], m
    balanced, recall, points = MEASURED[folder][c]
    assert m["balanced_accuracy"] >= balanced and m["infeasible_recall"] >= recall, m
    assert 100.0 * (m["accuracy"] - m["majority_baseline"]) >= points - 1e-9, m


def test_the_boundary_classifiers_beat_the_default_ones_on_fresh_seeds(shipped_on_fresh) -> None:  # type: ignore[no-untyped-def]
    """Same regressors (bit for bit), better classifiers: not worse on any category, better in balanced accuracy."""
    old, new = shipped_on_fresh["talos"], shipped_on_fresh["talos/boundary"]
    for c in map(str, CATEGORIES):
        assert new[c]["com_mae_mm"] == old[c]["com_mae_mm"] and new[c]["objective_mae"] == old[c]["objective_mae"]
        assert new[c]["accuracy"] >= old[c]["accuracy"] and new[c]["balanced_accuracy"] >= old[c]["balanced_accuracy"]
    assert sum(new[c]["balanced_accuracy"] for c in new) > sum(old[c]["balanced_accuracy"] for c in old) + 1.0
