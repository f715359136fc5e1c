"""``clamber evaluate fig7_7`` (plugins/clamber_capturability/experiment.py): rows, table, model identity."""
from __future__ import annotations

import json
import shutil

import pytest

from clamber.app.cli import main as cli_main
from clamber.formats.plan_reader import load_plan_document, plan_environment
from clamber.model.robot import load_robot
from clamber.validate import validate_plan
from clamber_capturability.experiment import SEED_FIGURES, load_results, models_identity, run, table


def row(scene: str, approach: str, seed: int, p: float | None, failed: int = 0, **extra) -> dict:
    out = {"scene": scene, "seed": seed, "approach": approach, "status": "success", "steps": 5,
           "first_s": 1.0, "best_s": 2.0, "predicted": None if approach == "baseline" else 0.9,
           "expansions": 100 + seed}
    if p is not None:
        out.update(p_success=p, monte_carlo={"p_success": p - 0.01}, failed=failed,
                   pairs={"swing": {"failed": failed, "total": 80}, "double_support": {"failed": 0, "total": 120},
                          "palm": {"failed": 0, "total": 0}})
    out.update(extra)
    return out


def test_the_table_gives_mean_and_spread_over_seeds_beside_the_seeds_numbers():
    rows = [row("rubble_with_wall", "swing", 0, 0.90, 10), row("rubble_with_wall", "swing", 1, 1.00, 0),
            row("rubble_with_wall", "baseline", 0, 0.80, 40),
            row("rubble_with_wall", "baseline", 1, None, status="no_plan")]
    lines = table(rows).splitlines()
    assert "bounded" not in lines[0]          # no row has the peak-|k| verdict
    baseline, swing = lines[2].split(" | "), lines[3].split(" | ")
    assert baseline[1:4] == ["baseline", "1/2", "5.0"]              # the failed plan is counted, not averaged
    assert swing[1:7] == ["swing", "2/2", "5.0 ± 0.0", "95.00 ± 5.00", "94.00 ± 5.00",
                          "5.0 ± 5.0 (5.0 ± 5.0 / 0.0 ± 0.0) of 200 ± 0"]
    assert swing[-4:] == ["90.00 ± 0.00", "– / –", str(SEED_FIGURES["rubble_with_wall"]["swing"][0]),
                          str(SEED_FIGURES["rubble_with_wall"]["swing"][1]) + " |"]
    bounded = row("narrow_flat", "baseline", 0, 1.0, bounded={"p_success": 0.5, "failed": 3})
    assert "bounded" in table([bounded]).splitlines()[0]


def test_finished_runs_are_tabulated_together_and_a_missing_one_is_exit_2(tmp_path, capsys):
    for scene in ("narrow_flat", "oil_platform"):
        (tmp_path / scene).mkdir()
        (tmp_path / scene / "results.json").write_text(json.dumps([row(scene, "baseline", 0, 0.5)]))
    rows = load_results([str(tmp_path / "narrow_flat"), str(tmp_path / "oil_platform" / "results.json")])
    assert [r["scene"] for r in rows] == ["narrow_flat", "oil_platform"]
    out = tmp_path / "table"
    assert cli_main(["evaluate", "fig7_7", f"results=[{tmp_path / 'narrow_flat'},{tmp_path / 'oil_platform'}]",
                     f"out={out}"]) == 0
    text = (out / "fig7_7.md").read_text()
    assert "| narrow_flat | baseline | 1/1 |" in text and "| oil_platform | baseline | 1/1 |" in text
    assert cli_main(["evaluate", "fig7_7", f"results=[{tmp_path / 'nowhere'}]", f"out={out}"]) == 2
    assert "evaluate fig7_7: results: no file" in capsys.readouterr().err


def test_the_model_identity_changes_with_the_networks(tmp_path):
    shipped = models_identity(None)
    assert shipped["folder"].endswith("models/talos") and len(shipped["networks_sha256"]) == 12
    copy = tmp_path / "talos"
    shutil.copytree(shipped["folder"], copy)
    assert models_identity(str(copy))["networks_sha256"] == shipped["networks_sha256"]
    with open(copy / "capture_3.pt", "ab") as f:
        f.write(b"\0")
    changed = models_identity(str(copy))
    assert changed["networks_sha256"] != shipped["networks_sha256"]
    assert changed["metadata_sha256"] == shipped["metadata_sha256"]


def test_a_disturbance_free_scene_gives_validated_plans_of_p_success_one(tmp_path):
    rows = run(["walk_flat_with_wall"], 1, ["worst_case"], 60.0, 200, None, None, tmp_path,
               overrides=["max_expansions=30"])
    (r,) = rows
    assert r["status"] == "success" and r["validation"] == "passed" and r["expansions"] <= 30
    document = load_plan_document(r["plan"])
    assert validate_plan(document, plan_environment(document, r["plan"]), load_robot("talos")).ok
    assert r["p_success"] == 1.0 and r["monte_carlo"]["p_success"] == 1.0 and r["failed"] == 0
    assert r["predicted"] == pytest.approx(1.0)            # no disturbance: c_cap = 0 on every transition
    assert r["models"]["training_rows"] == models_identity(None)["training_rows"]
    assert json.loads((tmp_path / "results.json").read_text()) == rows
    assert r["priced"] == {"swing": 1.0, "worst_case": 1.0}


def test_re_pricing_a_plan_gives_the_p_success_its_planner_recorded(tmp_path):
    from clamber.app.cli import compose, run_plan
    from clamber_capturability.experiment import APPROACHES, predicted_p_success

    estimator = "worst_case"
    path = tmp_path / "plan.json"
    cfg, registry = compose(["experiment=ch7_capturability", "env=narrow_flat", "max_expansions=30",
                             "progress=false", f"out={path}", "plot=null", *APPROACHES[estimator]])
    status, document = run_plan(cfg, registry, quiet=True)
    assert status == 0 and document["transitions"]
    recorded = document["stats"]["capturability"]["p_success"]
    assert 0.5 < recorded < 1.0                          # narrow_flat's pushes cost every transition something
    priced = predicted_p_success(document, plan_environment(document, str(path)), load_robot("talos"), registry,
                                 None)
    assert priced[estimator] == pytest.approx(recorded, rel=1e-6)
