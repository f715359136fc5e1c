"""The §5.5 regressors: numpy RBF SVR = scikit-learn's, the .npz round trip, and the shipped ``svr`` model."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from sklearn.svm import SVR

from clamber.errors import InputError
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.registry import build_registry
from clamber.testing.traversability import open_floor_context
from clamber_traversability.regressors import RBFRegressor, load_regressors, save_regressors
from clamber_traversability.svr_model import SHIPPED, SVRTraversability, SVRTraversabilityConfig
from clamber_traversability.training import mirrored_directions
from clamber_traversability.models import FeatureTraversability


@pytest.mark.parametrize("scaled", [False, True])
def test_numpy_prediction_equals_sklearn(scaled: bool, tmp_path) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(4)
    x = rng.uniform(0.0, 50.0, (60, 3))
    y = 111.0 * (1.0 - np.exp(-x[:, 0] / 20.0)) + rng.normal(0.0, 2.0, 60)
    lo, span = (x.min(axis=0), np.ptp(x, axis=0)) if scaled else (np.zeros(3), np.ones(3))
    y_lo, y_span = (float(y.min()), float(np.ptp(y))) if scaled else (0.0, 1.0)
    svr = SVR(kernel="rbf", C=500.0, epsilon=0.01, gamma="scale").fit((x - lo) / span, (y - y_lo) / y_span)
    regressor = RBFRegressor.from_svr(svr, lo, span, y_lo, y_span, (0, 1, 2))
    query = rng.uniform(-5.0, 60.0, (5000, 3))     # more rows than one kernel chunk
    expected = svr.predict((query - lo) / span) * y_span + y_lo
    np.testing.assert_allclose(regressor.raw(query), expected, rtol=1e-9, atol=1e-9)
    save_regressors(tmp_path / "r.npz", {"4/feet": regressor}, "robot")
    loaded, geometry = load_regressors(tmp_path / "r.npz")
    assert geometry == "robot" and list(loaded) == ["4/feet"] and loaded["4/feet"].columns == (0, 1, 2)
    np.testing.assert_array_equal(loaded["4/feet"].raw(query), regressor.raw(query))
    capped = RBFRegressor(**{**regressor.__dict__, "ceiling": 50.0}).predict(query)
    assert capped.min() >= 0.0 and capped.max() == 50.0


def test_mirrored_directions_swap_the_sideways_cells_only() -> None:
    directions = FeatureTraversability.directions
    mirror = mirrored_directions(directions)
    sideways = np.flatnonzero(np.abs(directions[:, 1]) > 0)
    assert len(sideways) == 2 and mirror[sideways[0]] == sideways[1] and mirror[sideways[1]] == sideways[0]
    assert all(mirror[k] == k for k in range(len(directions)) if k not in sideways)


def test_shipped_models_load_with_their_metrics() -> None:
    regressors, geometry = load_regressors(SHIPPED / "regressors.npz")
    assert geometry in ("text", "robot") and len(regressors) == 6 * 4
    record = json.loads((SHIPPED / "metrics.json").read_text())
    assert set(record["regressors"]) == set(regressors)
    assert record["test"]["samples"] > 0 and record["data"]["train_samples"] > record["test"]["samples"]


def test_the_shipped_model_orders_open_half_covered_and_no_foothold() -> None:
    """Moving +0.15 m (feet only): an open floor beats a window 0.1 m from the floor's edge (most of its forward
    steps off the floor: S_f 90 of 3792), which beats a window off the floor."""
    context = open_floor_context()
    model = SVRTraversability(SVRTraversabilityConfig(), context)
    forward = int(np.flatnonzero((FeatureTraversability.directions[:, 0] == 0.15))[0])
    windows = np.array([[0.0, 0.0, 0.0], [1.9, 0.0, 0.0], [6.0, 6.0, 0.0]])   # centre, near the edge, off it
    out = model.predict(context.environment, windows)
    assert out[0, forward, 0] > out[1, forward, 0] > out[2, forward, 0] == 0.0
    assert math.isclose(out[0, forward, 0], model.regressors[f"{forward}/feet"].ceiling)


def test_a_missing_model_folder_is_bad_input(tmp_path) -> None:  # type: ignore[no-untyped-def]
    context = PlanningContext(open_floor_context().environment, load_robot("talos"), 0, strategies=build_registry())
    with pytest.raises(InputError, match="no regressors.npz"):
        SVRTraversability(SVRTraversabilityConfig(path=str(tmp_path)), context)
