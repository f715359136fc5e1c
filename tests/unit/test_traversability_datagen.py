"""The ``traversability`` data kind end to end: ``clamber datagen`` (Alg. 4 labels) then ``clamber train`` (SVR)."""
from __future__ import annotations

import json

import numpy as np

from clamber.app.cli import main as cli
from clamber.data import read_shard, shard_path
from clamber_traversability.datagen import TEST_ENV_SEEDS, TRAIN_ENV_SEEDS, TRAVERSABILITY_DATA
from clamber_traversability.regressors import load_regressors

QUICK = ["max_starts=2", "max_expansions=10", "direction=4", "mode=feet", "workers=1"]


def test_datagen_and_train_one_regressor(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    data, held, models = tmp_path / "data", tmp_path / "held", tmp_path / "models"
    assert cli(["datagen", "traversability", "n=2", "shards=2", f"out={data}", "seed=3", *QUICK]) == 0
    manifest = json.loads((data / "manifest.json").read_text())
    assert manifest["complete"] and manifest["options"]["mode"] == "feet"
    arrays = [read_shard(shard_path(data, i), TRAVERSABILITY_DATA)[0] for i in range(2)]
    label = np.concatenate([a["label"] for a in arrays])
    assert len(label) == 2 and np.all(label >= 0)
    assert np.all(np.concatenate([a["label"] <= a["combinations"] for a in arrays]))
    assert np.all(np.concatenate([a["tried"] <= np.minimum(a["combinations"], 2) for a in arrays]))
    assert np.all(np.concatenate([a["direction"] for a in arrays]) == 4)
    seeds = np.concatenate([a["env_seed"] for a in arrays])
    assert np.all((seeds >= TRAIN_ENV_SEEDS.start) & (seeds < TRAIN_ENV_SEEDS.stop))
    # the same command again: every shard checked, none made again
    assert cli(["datagen", "traversability", "n=2", "shards=2", f"out={data}", "seed=3", *QUICK]) == 0
    assert "0 of 2 shards to make" in capsys.readouterr().err
    # a held-out set from the reserved environment seeds
    assert cli(["datagen", "traversability", "n=2", "shards=1", f"out={held}", "split=test", *QUICK]) == 0
    held_seeds = read_shard(shard_path(held, 0), TRAVERSABILITY_DATA)[0]["env_seed"]
    assert np.all((held_seeds >= TEST_ENV_SEEDS.start) & (held_seeds < TEST_ENV_SEEDS.stop))
    assert cli(["train", "traversability", f"data={data}", f"test={held}", f"out={models}",
                "C=500", "epsilon=0.01", "scale=true"]) == 0
    record = json.loads((models / "metrics.json").read_text())
    metrics = record["regressors"]
    assert set(metrics["4/feet"]) >= {"samples", "test", "mae", "train_labels", "test_labels", "ceiling"}
    assert metrics["4/feet"]["samples"] == 2 and metrics["4/feet"]["test"] == 2
    assert record["test"]["samples"] == 2 and record["data"]["options"]["max_starts"] == 2 and "max_starts=2" in record["data"]["command"]
    regressors, geometry = load_regressors(models / "regressors.npz")
    assert list(regressors) == ["4/feet"] and regressors["4/feet"].columns == (0,) and geometry == "text"
    # training on the reserved seeds is refused
    assert cli(["train", "traversability", f"data={held}", f"out={models}"]) == 2
    assert "reserved test seeds" in capsys.readouterr().err
