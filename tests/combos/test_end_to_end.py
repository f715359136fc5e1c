"""Plans on small builtin scenes, each re-checked by the independent validator."""
from __future__ import annotations

import json

import pytest

from clamber.app.cli import compose, run_plan
from clamber.app.compose import load_env
from clamber.validate import validate_plan

SCENES = ["flat", "stairs", "walk_flat_with_wall", "rubble_corridor"]


@pytest.mark.parametrize("scene", SCENES)
def test_plan_is_found_and_validates(scene: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    out, picture = tmp_path / "plan.json", tmp_path / "plan.png"
    cfg, registry = compose([f"env={scene}", f"out={out}", f"plot={picture}", "time_limit=20",
                             "search.stop_at_first=true", "progress=false"])
    code, document = run_plan(cfg, registry)
    assert code == 0 and document["status"] == "success"
    written = json.loads(out.read_text())
    assert written["stances"] == document["stances"]
    report = validate_plan(written, load_env(scene))
    assert report.ok, report.summary()
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert written["config"]["env"] == scene and written["solutions"]
    assert written["stats"]["expansions"] > 0


def test_same_seed_same_plan(tmp_path) -> None:  # type: ignore[no-untyped-def]
    plans = []
    for run in range(2):
        cfg, registry = compose(["env=rubble_corridor", f"out={tmp_path / f'{run}.json'}", "plot=null",
                                 "max_expansions=150", "time_limit=60", "search.epsilon=0.1", "progress=false"])
        plans.append(run_plan(cfg, registry)[1])
    assert plans[0]["stances"] == plans[1]["stances"]
    assert [s["cost"] for s in plans[0]["solutions"]] == [s["cost"] for s in plans[1]["solutions"]]


def test_no_plan_is_exit_1_with_reason(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "plan.json"
    cfg, registry = compose(["env=wide_gap", f"out={out}", "plot=null", "time_limit=5", "progress=false",
                             "transition.palms=false"])
    code, document = run_plan(cfg, registry)
    assert code == 1 and document["status"] == "no_plan"
    assert "exhausted" in document["message"] or "time limit" in document["message"]
    assert json.loads(out.read_text())["status"] == "no_plan"
