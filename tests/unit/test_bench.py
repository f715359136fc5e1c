"""clamber bench: a tiny smoke run (outputs exist and carry their fields) and its input errors.

Never asserts timings: this is a benchmark's plumbing, not a benchmark.
"""
from __future__ import annotations

import json

import pytest

from clamber.app.bench import default_scenes, parse_args, run_bench
from clamber.app.cli import main
from clamber.errors import InputError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
RUN_FIELDS = {"scene", "seed", "success", "status", "validation", "time_to_first_s", "time_to_best_s",
              "first_cost", "best_cost", "solutions", "steps", "palm_contacts", "expansions", "generated",
              "expansions_per_s", "rejections", "end_reason", "wall_s", "error"}
SCENE_FIELDS = {"runs", "successes", "success_rate", "median_time_to_first_s", "mean_time_to_first_s",
                "median_time_to_first_all_s", "median_best_cost", "median_steps", "median_expansions_per_s",
                "rejections", "end_reasons", "errors"}


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("bench")
    code = run_bench(["scenes=[flat]", "seeds=1", "time_limit=2", f"out_dir={out_dir}", "warmup=false"])
    return code, out_dir


def test_smoke_run_writes_json_with_records_aggregates_machine_and_config(smoke):
    code, out_dir = smoke
    assert code == 0
    results = json.loads((out_dir / "results.json").read_text())
    assert results["format"] == "clamber.bench/1"
    assert results["bench"]["scenes"] == ["flat"] and results["bench"]["seeds"] == [0]
    assert results["bench"]["time_limit"] == 2.0
    assert {"platform", "cpu_count", "python"} <= set(results["machine"])
    assert results["config"]["time_limit"] == 2 and results["config"]["plot"] is None
    assert "env" not in results["config"] and "search" in results["config"]
    [run] = results["runs"]
    assert RUN_FIELDS <= set(run)
    assert run["scene"] == "flat" and run["seed"] == 0 and isinstance(run["success"], bool)
    assert isinstance(run["rejections"], dict) and run["error"] is None
    assert SCENE_FIELDS <= set(results["scenes"]["flat"])
    assert results["scenes"]["flat"]["runs"] == 1
    assert [t["scene"] for t in results["targets"]] == ["flat"]


def test_smoke_run_writes_markdown_and_png(smoke):
    _, out_dir = smoke
    text = (out_dir / "results.md").read_text()
    assert "## Summary" in text and "## flat" in text and "| seed |" in text
    assert (out_dir / "results.png").read_bytes()[:8] == PNG_SIGNATURE


def test_parse_args_splits_bench_keys_from_plan_overrides():
    options, overrides = parse_args(["scenes=[flat,stairs]", "seeds=[3,7]", "heuristic=euclidean",
                                     "search.epsilon=0.1"])
    assert options["scenes"] == ["flat", "stairs"] and options["seeds"] == [3, 7]
    assert overrides == ["heuristic=euclidean", "search.epsilon=0.1", "time_limit=10.0"]
    options, overrides = parse_args(["time_limit=4"])
    assert options["seeds"] == [0, 1, 2, 3, 4] and overrides == ["time_limit=4"]
    assert options["scenes"] == default_scenes()
    assert not any(name in default_scenes() for name in ("narrow_flat", "rubble_with_wall", "oil_platform"))


@pytest.mark.parametrize("argv, words", [
    (["scenes=[flat,nowhere]"], ["nowhere", "rubble_corridor"]),
    (["seeds=0"], ["seeds", "positive"]),
    (["seeds=two"], ["seeds"]),
    (["env=flat"], ["scenes="]),
    (["heuristic=euclidean,dijkstra_grid"], ["sweep"]),
    (["--cfg"], ["unexpected"]),
])
def test_bad_input_is_an_input_error(argv, words):
    with pytest.raises(InputError) as caught:
        run_bench(argv)
    assert all(word in str(caught.value) for word in words)


def test_cli_prints_one_line_and_exits_2(tmp_path, capsys):
    assert main(["bench", "scenes=[nowhere]", f"out_dir={tmp_path}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("clamber: error:") and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())
