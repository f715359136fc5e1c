"""The ``traversability`` data kind end to end: ``clamber datagen`` (Alg. 4 labels) then ``clamber train`` (SVR)."""
from __future__ import annotations

import json
import pickle

import numpy as np

from clamber.app.cli import main as cli
from clamber.data import read_shard, shard_path
from clamber_traversability.datagen import TRAVERSABILITY_DATA


def test_datagen_and_train_one_regressor(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    data, models = tmp_path / "data", tmp_path / "models"
    quick = ["max_starts=2", "max_expansions=10", "direction=4", "mode=feet", "seed=3", "workers=1"]
    assert cli(["datagen", "traversability", "n=4", "shards=2", f"out={data}", *quick]) == 0
    manifest = json.loads((data / "manifest.json").read_text())
    assert manifest["complete"] and manifest["options"]["mode"] == "feet"
    arrays = [read_shard(shard_path(data, i), TRAVERSABILITY_DATA)[0] for i in range(2)]
    label = np.concatenate([a["label"] for a in arrays])
    assert len(label) == 4 and np.all(label >= 0)
    assert np.all(np.concatenate([a["label"] <= a["combinations"] for a in arrays]))
    assert np.all(np.concatenate([a["direction"] for a in arrays]) == 4)
    # the same command again: every shard checked, none made again
    assert cli(["datagen", "traversability", "n=4", "shards=2", f"out={data}", *quick]) == 0
    assert "0 of 2 shards to make" in capsys.readouterr().err
    assert cli(["train", "traversability", f"data={data}", f"out={models}", "test_fraction=0.5",
                "C=500", "epsilon=0.01", "scale=true"]) == 0
    metrics = json.loads((models / "metrics.json").read_text())["regressors"]
    assert set(metrics["4/feet"]) >= {"samples", "train", "test", "mae", "label_quantiles"}
    assert metrics["4/feet"]["samples"] == 4 and metrics["4/feet"]["test"] == 2
    regressors = pickle.loads((models / "regressors.pkl").read_bytes())
    assert list(regressors) == ["4/feet"] and regressors["4/feet"]["columns"] == (0,)
