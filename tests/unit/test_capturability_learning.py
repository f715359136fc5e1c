"""`clamber datagen capturability` + `clamber train capturability` end to end, and the training metrics."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from clamber.app.cli import main
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.scenes import load_scene
from clamber_capturability.model import LearnedCapturability
from clamber_capturability.train import balanced_rows, classification_metrics

def _clamber(capsys, *args: str) -> tuple[int, str]:  # type: ignore[no-untyped-def]
    """``clamber ARGS`` in this process (the CLI's ``main``): exit status and stderr."""
    capsys.readouterr()
    status = main(list(args))
    return status, capsys.readouterr().err


def test_tiny_datagen_and_training_end_to_end(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    train, test, out = tmp_path / "train", tmp_path / "test", tmp_path / "models"
    made = _clamber(capsys, "datagen", "capturability", "n=40", "shards=2", "workers=1", "seed=5", f"out={train}")
    assert made[0] == 0, made[1]
    held = _clamber(capsys, "datagen", "capturability", "n=16", "shards=1", "workers=1", "seed=900123", "split=test",
                    f"out={test}")
    assert held[0] == 0, held[1]
    trained = _clamber(capsys, "train", "capturability", f"data={train}", f"test={test}", f"out={out}", "epochs=2")
    assert trained[0] == 0, trained[1]
    assert sorted(p.name for p in out.iterdir()) == ["capture_0.pt", "capture_1.pt", "capture_2.pt",
                                                      "capture_3.pt", "metadata.json", "metrics.json"]
    metadata = json.loads((out / "metadata.json").read_text())
    assert metadata["robot"] == "talos" and metadata["data"]["rows"] == 40
    assert metadata["inputs"] == {"0": 12, "1": 18, "2": 18, "3": 18}
    for entry in metadata["metrics"].values():
        assert entry["train_rows"] + entry["validation_rows"] == 10
        assert entry["held_out_as_drawn"]["n"] == 4
    manifest = json.loads((train / "manifest.json").read_text())
    assert manifest["complete"] and manifest["options"] == {"robot": "talos", "split": "train",
                                                            "networks": [0, 1, 2, 3]}
    context = PlanningContext(load_scene("walk_flat_with_wall", 0), load_robot("talos"), 0)
    trained_model = LearnedCapturability(LearnedCapturability.Config(models=str(out)), context)
    assert set(trained_model.networks) == {0, 1, 2, 3}


def test_networks_option_draws_only_the_chosen_options_and_more_folders_join(  # type: ignore[no-untyped-def]
        tmp_path: Path, capsys) -> None:
    base, extra, test, out = tmp_path / "base", tmp_path / "extra", tmp_path / "test", tmp_path / "models"
    assert _clamber(capsys, "datagen", "capturability", "n=40", "shards=2", "workers=1", "seed=5",
                    f"out={base}")[0] == 0
    made = _clamber(capsys, "datagen", "capturability", "n=6", "shards=1", "workers=1", "seed=6", "networks=[1,0]",
                    f"out={extra}")
    assert made[0] == 0, made[1]
    with np.load(extra / "shard_00000.npz") as shard:
        assert {c: len(shard[f"y_{c}"]) for c in range(4)} == {0: 3, 1: 3, 2: 0, 3: 0}
        assert shard["x_0"].shape == (3, 12) and shard["x_2"].shape == (0, 18)
    assert json.loads((extra / "manifest.json").read_text())["options"]["networks"] == [1, 0]
    assert _clamber(capsys, "datagen", "capturability", "n=8", "shards=1", "workers=1", "seed=900124", "split=test",
                    f"out={test}")[0] == 0
    trained = _clamber(capsys, "train", "capturability", f"data={base}", f"more=[{extra}]", f"test={test}",
                       f"out={out}", "epochs=1", "weight_decay=0.01", "schedule=cosine")
    assert trained[0] == 0, trained[1]
    metadata = json.loads((out / "metadata.json").read_text())
    assert metadata["data"]["rows"] == 46
    assert metadata["data"]["rows_per_network"] == {"0": 13, "1": 13, "2": 10, "3": 10}
    assert [f["seed"] for f in metadata["data"]["folders"]] == [5, 6]
    assert metadata["data"]["folders"][1]["rows"] == {"0": 3, "1": 3, "2": 0, "3": 0}
    assert metadata["training"]["optimizer"] == "AdamW" and metadata["training"]["schedule"] == "cosine"
    assert metadata["metrics"]["0"]["train_rows"] + metadata["metrics"]["0"]["validation_rows"] == 13
    for bad in ("[4]", "[0,0]", "[]"):
        refused = _clamber(capsys, "datagen", "capturability", "n=2", "shards=1", "workers=1", f"networks={bad}",
                           f"out={tmp_path / 'bad'}")
        assert refused[0] == 2 and "networks=" in refused[1].strip().splitlines()[-1], refused[1]
    wrong = _clamber(capsys, "train", "capturability", f"data={base}", f"more=[{test}]", f"out={out}", "epochs=1")
    assert wrong[0] == 2 and "is held-out data (split=test)" in wrong[1]


def test_held_out_and_training_seeds_do_not_mix(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    refused = _clamber(capsys, "datagen", "capturability", "n=4", "shards=1", "workers=1", "seed=900001",
                       f"out={tmp_path / 'a'}")
    assert refused[0] == 2
    assert refused[1].strip().splitlines()[-1].startswith("clamber: error: datagen capturability: seed=900001")
    made = _clamber(capsys, "datagen", "capturability", "n=4", "shards=1", "workers=1", "seed=900001", "split=test",
                    f"out={tmp_path / 'b'}")
    assert made[0] == 0, made[1]
    wrong = _clamber(capsys, "train", "capturability", f"data={tmp_path / 'b'}", f"out={tmp_path / 'm'}", "epochs=1")
    assert wrong[0] == 2 and "is held-out data (split=test)" in wrong[1]


def test_classification_metrics_and_balanced_rows() -> None:
    predicted = np.array([1, 1, 0, 0, 1, 0], dtype=bool)
    label = np.array([1, 0, 0, 1, 1, 0], dtype=bool)
    m = classification_metrics(predicted, label)
    assert m == {"n": 6, "capturable": 3, "precision": 2 / 3, "recall": 2 / 3, "accuracy": 4 / 6,
                 "majority_baseline": 0.5, "non_capturable_caught": 2 / 3}
    assert balanced_rows(np.array([1, 1, 1, 0, 1, 0]), per_class=5).tolist() == [0, 1, 3, 5]
    assert balanced_rows(np.array([1, 1, 1, 0, 1, 0]), per_class=1).tolist() == [0, 3]
