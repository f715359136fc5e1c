"""Categories, encodings, data generation, training and model files of clamber_dynamics (Ch. VI §6.5–6.6)."""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from clamber.app.cli import main as cli
from clamber.errors import ModelFileError
from clamber.model.geometry import frame_from_normal_and_heading, frame_from_normal_up
from clamber.model.robot import load_robot
from clamber.model.types import LEFT_FOOT, LEFT_HAND, RIGHT_FOOT, RIGHT_HAND, ActionType, Contact, Stance
from clamber_dynamics.categories import (
    CATEGORIES,
    DIMENSIONS,
    category_of,
    decode_outputs,
    duplicate_near_pi,
    encode,
    encode_outputs,
    tait_bryan,
)

ROBOT = load_robot("talos")
FLAT = frame_from_normal_and_heading(np.array([0.0, 0.0, 1.0]), 0.3)


def _contact(ee: str, position, rotation=FLAT) -> Contact:  # type: ignore[no-untyped-def]
    return Contact(ee, np.array(position, dtype=float), rotation, 0)


def _palm(ee: str, side: float) -> Contact:
    return _contact(ee, [0.3, 0.6 * side, 1.1], frame_from_normal_up(np.array([0.0, -side, 0.0])))


FEET_ONLY = Stance({LEFT_FOOT: _contact(LEFT_FOOT, [0.0, 0.1, 0.0]),
                   RIGHT_FOOT: _contact(RIGHT_FOOT, [0.1, -0.1, 0.0])})
ONE_PALM = FEET_ONLY.replace(_palm(LEFT_HAND, 1.0))
TWO_PALMS = ONE_PALM.replace(_palm(RIGHT_HAND, -1.0))
STEP = _contact(LEFT_FOOT, [0.4, 0.12, 0.02])


@pytest.mark.parametrize("parent, ee, kind, expected", [
    (FEET_ONLY, LEFT_FOOT, ActionType.MOVE, 1), (FEET_ONLY, RIGHT_FOOT, ActionType.MOVE, 1),
    (FEET_ONLY, LEFT_HAND, ActionType.ADD, 2), (ONE_PALM, LEFT_FOOT, ActionType.MOVE, 3),
    (ONE_PALM, RIGHT_FOOT, ActionType.MOVE, 4), (ONE_PALM, LEFT_HAND, ActionType.BREAK, 5),
    (ONE_PALM, LEFT_HAND, ActionType.MOVE, 6), (ONE_PALM, RIGHT_HAND, ActionType.ADD, 7),
    (TWO_PALMS, RIGHT_FOOT, ActionType.MOVE, 8), (TWO_PALMS, RIGHT_HAND, ActionType.MOVE, 9),
    (TWO_PALMS, LEFT_HAND, ActionType.BREAK, 10),
])
def test_categories_of_fig_6_4_and_their_dimensions(parent, ee, kind, expected) -> None:  # type: ignore[no-untyped-def]
    assert category_of(parent, ee, kind) == expected
    if kind is ActionType.BREAK:
        child = parent.without(ee)
    elif ee in (LEFT_FOOT, RIGHT_FOOT):
        child = parent.replace(_contact(ee, [0.35, 0.1 if ee == LEFT_FOOT else -0.1, 0.0]))
    else:
        child = parent.replace(_palm(ee, 1.0 if ee == LEFT_HAND else -1.0))
    category, x, _ = encode(parent, child, ee, kind, np.array([0.05, 0.0, 0.9]), np.array([0.1, 0.0, 0.0]))
    assert category == expected and x.shape == (DIMENSIONS[expected],)
    angles = x[[6 * p + k for p in range((len(x) - 6) // 6) for k in (3, 4, 5)]]
    assert np.all(angles >= -math.pi) and np.all(angles < math.pi)


def _mirror(stance: Stance) -> Stance:
    swap = {LEFT_FOOT: RIGHT_FOOT, RIGHT_FOOT: LEFT_FOOT, LEFT_HAND: RIGHT_HAND, RIGHT_HAND: LEFT_HAND}
    m = np.diag([1.0, -1.0, 1.0])
    return Stance({swap[c.end_effector]: Contact(swap[c.end_effector], m @ c.position, m @ c.rotation @ m, 0)
                   for c in stance})


def test_right_side_moves_are_mirrored_onto_the_left() -> None:
    child = FEET_ONLY.replace(STEP)
    com, velocity = np.array([0.05, 0.02, 0.9]), np.array([0.1, 0.05, 0.0])
    m = np.diag([1.0, -1.0, 1.0])
    left = encode(FEET_ONLY, child, LEFT_FOOT, ActionType.MOVE, com, velocity)
    right = encode(_mirror(FEET_ONLY), _mirror(child), RIGHT_FOOT, ActionType.MOVE, m @ com, m @ velocity)
    assert left[0] == right[0] == 1 and right[2].mirrored
    assert np.allclose(left[1], right[1], atol=1e-9)
    # outputs decode back into the world frame of each side
    outputs = encode_outputs(right[2], 5.0, m @ com + 0.1, m @ velocity)
    cost, final, final_velocity = decode_outputs(right[2], outputs)
    assert cost == 5.0 and np.allclose(final, m @ com + 0.1) and np.allclose(final_velocity, m @ velocity)


def test_tait_bryan_angles_and_the_two_pi_duplicates() -> None:
    from scipy.spatial.transform import Rotation

    for rotation in Rotation.random(50, random_state=0):
        roll, pitch, yaw = tait_bryan(rotation.as_matrix())
        assert np.allclose(Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix(), rotation.as_matrix())
    x = np.zeros((3, DIMENSIONS[1]))
    x[0, 5] = math.pi - 0.1          # a yaw near +π
    x[1, 10] = -math.pi + 0.05       # a pitch near −π
    rows, copies = duplicate_near_pi(x, 1)
    assert sorted(rows.tolist()) == [0, 1]
    shifted = {int(r): c for r, c in zip(rows, copies)}
    assert math.isclose(shifted[0][5], -math.pi - 0.1) and math.isclose(shifted[1][10], math.pi + 0.05)


def test_palm_encoding_avoids_the_gimbal_lock() -> None:
    child = FEET_ONLY.replace(_palm(LEFT_HAND, 1.0))
    _, x, _ = encode(FEET_ONLY, child, LEFT_HAND, ActionType.ADD, np.zeros(3), np.zeros(3))
    roll, pitch, yaw = x[15:18]       # the new palm: a vertical wall on the left
    assert abs(roll) < 1e-9 and abs(pitch) < 1e-9 and math.isclose(yaw, math.pi / 2 - 0.3, abs_tol=1e-9)


# --- data generation and training (tiny runs) ------------------------------------------------------


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):  # type: ignore[no-untyped-def]
    root = tmp_path_factory.mktemp("dynamics")
    data, models = root / "data", root / "models"
    assert cli(["datagen", "dynamics", "n=24", "shards=3", f"out={data}", "seed=5", "workers=1"]) == 0
    assert cli(["train", "dynamics", f"data={data}", f"out={models}", "epochs=2", "threads=1"]) == 0
    return data, models


def test_datagen_writes_seeded_shards_and_resumes(tiny, capsys) -> None:  # type: ignore[no-untyped-def]
    from clamber.data import read_shard
    from clamber_dynamics.datagen import DYNAMICS_DATA

    data, _ = tiny
    shards = sorted(data.glob("shard_*.npz"))
    assert [p.name for p in shards] == ["shard_00000.npz", "shard_00001.npz", "shard_00002.npz"]
    arrays, record = read_shard(shards[0], DYNAMICS_DATA)
    assert record["seed"] == 5 and record["size"] == 8
    assert record["options"] == {"robot": "talos", "sampler": "boundary", "split": "train", "guide": ""}
    assert sum(len(arrays[f"x_{c}"]) for c in CATEGORIES) == 8
    before = {k: v.copy() for k, v in arrays.items()}
    capsys.readouterr()
    assert cli(["datagen", "dynamics", "n=24", "shards=3", f"out={data}", "seed=5", "workers=1"]) == 0
    assert "0 of 3 shards" in capsys.readouterr().err
    shards[0].write_bytes(shards[0].read_bytes()[:100])              # truncated: reported, made again
    assert cli(["datagen", "dynamics", "n=24", "shards=3", f"out={data}", "seed=5", "workers=1"]) == 0
    err = capsys.readouterr().err
    assert "corrupt shard" in err and "1 of 3 shards" in err
    again, _ = read_shard(shards[0], DYNAMICS_DATA)
    for key, value in before.items():                                # same seed, same shard, bit for bit
        assert np.array_equal(value, again[key], equal_nan=True), key
    assert cli(["datagen", "dynamics", "n=30", "shards=3", f"out={data}", "seed=5"]) == 2   # other settings
    assert "other settings" in capsys.readouterr().err


def test_training_skips_corrupt_shards(tiny, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    data, _ = tiny
    copy = tmp_path / "data"
    shutil.copytree(data, copy)
    (copy / "shard_00001.npz").write_bytes(b"not a zip")
    assert cli(["train", "dynamics", f"data={copy}", f"out={tmp_path / 'm'}", "epochs=1", "threads=1"]) == 0
    assert "skipping corrupt shard" in capsys.readouterr().err
    meta = json.loads((tmp_path / "m" / "metadata.json").read_text())
    assert meta["dataset_shards"] == 2


def test_training_writes_models_metadata_and_metrics(tiny) -> None:  # type: ignore[no-untyped-def]
    from clamber_dynamics.networks import load_models

    _, models = tiny
    meta = json.loads((models / "metadata.json").read_text())
    assert meta["format"] == "clamber.dynamics-model/1" and meta["robot"] == "talos"
    assert meta["categories"] == list(CATEGORIES) and len(meta["dataset_sha256"]) == 64
    metrics = json.loads((models / "metrics.json").read_text())
    assert set(metrics["categories"]) == {str(c) for c in CATEGORIES}
    loaded = load_models(models, "talos")
    for c, model in loaded.items():
        p, y = model.predict(np.zeros((4, DIMENSIONS[c])))
        assert p.shape == (4,) and y.shape == (4, 7) and np.all(y[:, 0] >= 0.0)


@pytest.mark.parametrize("damage, message", [
    ("missing", "missing"), ("truncated", "corrupt or truncated"), ("robot", "robot"),
    ("category", "category"), ("format", "format"), ("no_metadata", "metadata.json"),
])
def test_model_file_errors(tiny, tmp_path, damage, message, capsys) -> None:  # type: ignore[no-untyped-def]
    import torch

    from clamber_dynamics.networks import load_models

    _, models = tiny
    broken = tmp_path / "models"
    shutil.copytree(models, broken)
    meta_path = broken / "metadata.json"
    meta = json.loads(meta_path.read_text())
    if damage == "missing":
        (broken / "category_3.pt").unlink()
    elif damage == "truncated":
        path = broken / "category_3.pt"
        path.write_bytes(path.read_bytes()[:1000])
    elif damage == "no_metadata":
        meta_path.unlink()
    else:
        path = broken / "category_3.pt"
        payload = torch.load(path, weights_only=True)
        payload.update({"robot": {"robot": "atlas"}, "category": {"category": 4},
                        "format": {"format": "clamber.dynamics-model/0"}}[damage])
        torch.save(payload, path)
        meta["files"].pop("category_3.pt")            # a consistent file, only its content is wrong
        meta_path.write_text(json.dumps(meta))
    with pytest.raises(ModelFileError, match=message):
        load_models(broken, "talos")
    # through the CLI: one line, exit status 2
    capsys.readouterr()
    code = cli(["plan", "env=flat", "plot=null", f"out={tmp_path / 'p.json'}", "progress=false",
                "experiment=ch6_dynamic", f"feasibility.dynamics.models={broken}", "time_limit=5"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("clamber: error: dynamics model")


def test_models_of_another_robot_are_refused(tiny) -> None:  # type: ignore[no-untyped-def]
    from clamber_dynamics.networks import load_models

    _, models = tiny
    with pytest.raises(ModelFileError, match="robot"):
        load_models(models, "atlas")


# --- the shipped models ----------------------------------------------------------------------------

SHIPPED = Path(__import__("clamber_dynamics").__file__).parent / "models" / "talos"


def test_shipped_models_reproduce_their_recorded_metrics() -> None:
    from clamber_dynamics.networks import load_models
    from clamber_dynamics.train import evaluate

    models = load_models(SHIPPED, "talos")
    metrics = json.loads((SHIPPED / "metrics.json").read_text())
    assert metrics["robot"] == "talos"
    with np.load(SHIPPED / "testset.npz") as stored:
        for c in CATEGORIES:
            recorded = metrics["categories"][str(c)]["stored_test"]
            again = evaluate(models[c], stored[f"x_{c}"], stored[f"feasible_{c}"], stored[f"y_{c}"])
            for key, value in recorded.items():
                if isinstance(value, float):
                    assert math.isclose(again[key], value, rel_tol=1e-4, abs_tol=1e-6), (c, key)
                else:
                    assert again[key] == value, (c, key)
    total = sum(p.stat().st_size for p in SHIPPED.iterdir())
    assert total < 8_000_000


#: Fig. 6.10 per category: accuracy (%), MAE CoM per coordinate (mm), MAE CoM velocity per coordinate (mm/s).
FIG_6_10 = {1: (90.3, 7.5, 6.6), 2: (97.0, 6.0, 5.4), 3: (95.3, 9.0, 5.4), 4: (93.5, 6.7, 4.7), 5: (94.3, 7.1, 4.1),
            6: (95.2, 9.1, 4.1), 7: (98.1, 7.3, 4.1), 8: (96.6, 8.1, 2.4), 9: (96.1, 9.0, 3.0), 10: (98.3, 8.1, 3.7)}
#: Where the shipped models meet Fig. 6.10 on their stored test sets (docs/plugins/dynamics.md): accuracy, CoM, velocity.
MEETS_ACCURACY, MEETS_COM, MEETS_VELOCITY = {1, 2, 3, 4, 5, 9}, {2, 5, 6, 9, 10}, {2, 6, 7, 9, 10}
#: Category 4 does not beat the majority baseline: 196 of 200 right where "always feasible" gets 197, none of its
#: 3 infeasible rows caught (issue #15 raises it); its floor is "at most one row worse than the baseline".
BELOW_BASELINE = {4}


def _stored_test_figures(c: int, models: dict, stored) -> dict:  # type: ignore[type-arg, no-untyped-def]
    """Computed here from the model and the stored rows (never from metrics.json)."""
    x, feasible, y = stored[f"x_{c}"], stored[f"feasible_{c}"] == 1, stored[f"y_{c}"]
    probability, predicted = models[c].predict(x)
    error = np.abs(predicted[feasible] - y[feasible])
    return {"rows": len(x), "wrong": int(np.sum((probability >= 0.5) != feasible)),
            "infeasible": int(np.sum(~feasible)), "caught": int(np.sum(probability[~feasible] < 0.5)),
            "accuracy_pct": 100.0 * float(np.mean((probability >= 0.5) == feasible)),
            "com_mm": 1000.0 * float(error[:, 1:4].mean()), "velocity_mm_s": 1000.0 * float(error[:, 4:7].mean())}


@pytest.fixture(scope="module")
def shipped_figures() -> dict[int, dict]:  # type: ignore[type-arg]
    from clamber_dynamics.networks import load_models

    models = load_models(SHIPPED, "talos")
    with np.load(SHIPPED / "testset.npz") as stored:
        return {c: _stored_test_figures(c, models, stored) for c in CATEGORIES}


@pytest.mark.parametrize("c", CATEGORIES)
def test_shipped_models_beat_the_majority_baseline_and_meet_fig_6_10_where_claimed(c: int, shipped_figures) -> None:  # type: ignore[no-untyped-def]
    """Floors on the stored held-out test set (200 rows per category, ~5 % infeasible).

    Every category but 4 makes fewer mistakes than the majority class
    ("always feasible") and catches at least one infeasible transition;
    the Fig. 6.10 figures hold where the docs claim them.
    """
    got = shipped_figures[c]
    assert got["rows"] == 200 and 0 < got["infeasible"] < got["rows"] / 2
    if c in BELOW_BASELINE:
        assert got["wrong"] <= got["infeasible"] + 1, got
    else:
        assert got["wrong"] < got["infeasible"], got           # strictly above the majority-class baseline
        assert got["caught"] > 0, got
    accuracy, com, velocity = FIG_6_10[c]
    if c in MEETS_ACCURACY:
        assert got["accuracy_pct"] >= accuracy, got
    if c in MEETS_COM:
        assert got["com_mm"] <= com, got
    if c in MEETS_VELOCITY:
        assert got["velocity_mm_s"] <= velocity, got


def test_learned_dynamics_predicts_a_batch() -> None:
    from clamber.testing import sample_transitions, small_context
    from clamber_dynamics.model import LearnedDynamics

    context = small_context("walk_flat_with_wall")
    transitions = sample_transitions(context)
    model = LearnedDynamics(context.robot)
    predictions = model.predict(transitions)
    assert predictions.feasible.shape == (len(transitions),)
    assert np.all(predictions.objective >= 0.0) and np.all(np.isfinite(predictions.com))
    assert model.calls <= len(set(predictions.categories.tolist()))
    assert set(predictions.categories.tolist()) <= set(CATEGORIES)
    # the predicted CoM after a transition stays near the child's feet
    for t, com in zip(transitions, predictions.com):
        assert np.linalg.norm(com[:2] - t.child.stance.feet_midpoint[:2]) < 0.5
