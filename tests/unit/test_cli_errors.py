"""The real ``clamber`` command (SPEC §3) run as a subprocess.

Bad input or configuration: exit status 2, one stderr line ``clamber: error: …`` naming the
file, key or value at fault, no traceback, and no plan file written. Each call costs a
couple of seconds of imports, so the cases are few.
"""
from __future__ import annotations

import json
import os
import subprocess
import textwrap
import sys
from pathlib import Path

import pytest
import yaml

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples" / "formats"


def clamber(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "clamber.app.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def assert_input_error(result: subprocess.CompletedProcess, *expected: str) -> str:
    """Exit 2, a single stderr line ``clamber: error: …`` containing ``expected``, no traceback."""
    detail = f"exit {result.returncode}\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}"
    assert result.returncode == 2, detail
    assert "Traceback" not in result.stderr and "Traceback" not in result.stdout, detail
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, detail
    assert lines[0].startswith("clamber: error: "), detail
    for text in expected:
        assert text in lines[0], f"{text!r} not in {lines[0]!r}"
    return lines[0]


def plan_args(tmp_path: Path, *overrides: str) -> list[str]:
    """``plan`` with the outputs in ``tmp_path`` and a tiny time limit (the overrides come last)."""
    return ["plan", f"out={tmp_path / 'plan.json'}", f"plot={tmp_path / 'plan.png'}", "time_limit=0.2",
            "progress=false", *overrides]


def assert_nothing_written(tmp_path: Path, *inputs: str) -> None:
    left = sorted(p.name for p in tmp_path.iterdir() if p.name not in inputs)
    assert left == [], f"files written: {left}"


# --- exit status 2 -----------------------------------------------------------------------------------------

def test_plan_with_a_non_convex_environment_file(tmp_path):
    document = {
        "format": "clamber.environment/1",
        "surfaces": [{"vertices": [[-1, -1, 0], [2, -1, 0], [0.5, 0, 0], [2, 1, 0], [-1, 1, 0]]}],
        "start": {"left_foot": {"position": [0, 0.1, 0], "quaternion": [0, 0, 0, 1]},
                  "right_foot": {"position": [0, -0.1, 0], "quaternion": [0, 0, 0, 1]}},
        "goal": {"position": [1.5, 0.5, 0], "radius": 0.2},
    }
    bad = tmp_path / "dart.yaml"
    bad.write_text(yaml.safe_dump(document))
    result = clamber(*plan_args(tmp_path, f"env={bad}"), cwd=tmp_path)
    assert_input_error(result, "dart.yaml", "surfaces[0]", "non-convex")
    assert_nothing_written(tmp_path, "dart.yaml")


def test_plan_with_an_unknown_scene(tmp_path):
    result = clamber(*plan_args(tmp_path, "env=nonexistent_scene"), cwd=tmp_path)
    assert_input_error(result, "nonexistent_scene", "flat")
    assert_nothing_written(tmp_path)


def test_plan_with_an_unknown_heuristic(tmp_path):
    result = clamber(*plan_args(tmp_path, "heuristic=nope"), cwd=tmp_path)
    assert_input_error(result, "nope", "available", "euclidean")
    assert_nothing_written(tmp_path)


def test_plan_with_an_unknown_strategy_option(tmp_path):
    result = clamber(*plan_args(tmp_path, "heuristic.nope=1"), cwd=tmp_path)
    assert_input_error(result, "heuristic.nope")
    assert_nothing_written(tmp_path)


def test_plan_with_a_negative_time_limit(tmp_path):
    result = clamber(*plan_args(tmp_path, "time_limit=-1"), cwd=tmp_path)
    assert_input_error(result, "time_limit", "-1")
    assert_nothing_written(tmp_path)


def test_plan_into_a_missing_folder(tmp_path):
    result = clamber("plan", "out=/nonexistent_dir/plan.json", f"plot={tmp_path / 'plan.png'}",
                     "time_limit=0.2", "progress=false", cwd=tmp_path)
    assert_input_error(result, "out", "/nonexistent_dir")
    assert_nothing_written(tmp_path)
    assert not Path("/nonexistent_dir").exists()


def test_plan_with_an_unknown_robot(tmp_path):
    result = clamber(*plan_args(tmp_path, "robot=nope"), cwd=tmp_path)
    assert_input_error(result, "robot", "nope", "talos")
    assert_nothing_written(tmp_path)


# Bad values of the top-level keys and of strategy options, checked before planning (in-process: each
# case composes the config only, so no subprocess start-up is paid).
@pytest.mark.parametrize("overrides, expected", [
    (["seed=abc"], "seed must be an integer, got 'abc'"),
    (["seed=1.7"], "seed must be an integer, got 1.7"),
    (["max_expansions=abc"], "max_expansions must be an integer or null, got 'abc'"),
    (["max_expansions=0"], "max_expansions must be > 0, got 0"),
    (["out=null"], "out must be a string, got null"),
    (["progress=3"], "progress must be true or false, got 3"),
    (["time_limit=nan"], "time_limit must be a finite number, got nan"),
    (["edge_cost.distance.w_step=-20"], "edge_cost.distance.w_step must be ≥ 0, got -20"),
    (["edge_cost.distance.w_step=nan"], "edge_cost.distance.w_step must be a finite number, got nan"),
    (["edge_cost.distance.w_step=inf"], "edge_cost.distance.w_step must be a finite number, got inf"),
    (["edge_cost.distance.w_step=abc"], "edge_cost.distance.w_step"),
    (["heuristic=dijkstra_grid", "heuristic.resolution=0"], "heuristic.resolution must be > 0, got 0"),
    (["heuristic=dijkstra_grid", "heuristic.heading_bins=1.5"], "heuristic.heading_bins"),
    (["search.epsilon=1"], "search.epsilon must be < 1, got 1"),
    (["time_limit=true"], "time_limit must be a number, got True"),
    (["~seed"], "seed= is required"),
    (["seed=${nope}"], "seed: Interpolation key 'nope' not found"),
    (["robot.mass=abc"], "robot.mass must be a finite number, got 'abc'"),
    (["robot.mass=-1"], "robot.mass must be > 0, got -1"),
    (["-m", "edge_cost.distance.w_step=1,-20"],
     "sweep job edge_cost.distance.w_step=-20: edge_cost.distance.w_step must be ≥ 0, got -20"),
    (["-m", "seed=0,1,abc"], "sweep job seed=abc: seed must be an integer, got 'abc'"),
    (["-m", "heuristic=euclidean,dijkstra_grid", "heuristic.resolution=0"], "heuristic.resolution"),
])
def test_plan_with_a_bad_value(tmp_path, monkeypatch, capsys, overrides, expected):
    from clamber.app.cli import main

    monkeypatch.chdir(tmp_path)
    code = main([*plan_args(tmp_path, f"hydra.sweep.dir={tmp_path / 'multirun'}"), *overrides])
    captured = capsys.readouterr()
    assert_input_error(subprocess.CompletedProcess([], code, captured.out, captured.err), expected)
    assert_nothing_written(tmp_path)


def test_a_sweep_reads_every_job_s_environment_file_before_any_job_runs(tmp_path, monkeypatch, capsys):
    bad = tmp_path / "dart.yaml"
    bad.write_text(yaml.safe_dump({"format": "clamber.environment/1", "surfaces": [
        {"vertices": [[-1, -1, 0], [2, -1, 0], [0.5, 0, 0], [2, 1, 0], [-1, 1, 0]]}]}))
    from clamber.app.cli import main

    monkeypatch.chdir(tmp_path)
    code = main([*plan_args(tmp_path, f"hydra.sweep.dir={tmp_path / 'multirun'}"), "-m", f"env=flat,{bad}"])
    captured = capsys.readouterr()
    line = assert_input_error(subprocess.CompletedProcess([], code, captured.out, captured.err), "dart.yaml")
    assert line.startswith(f"clamber: error: sweep job env={bad}: ")
    assert_nothing_written(tmp_path, "dart.yaml")


def test_internal_errors_are_exit_3_never_bad_input(tmp_path):
    """A third-party plugin with bugs (installed as a real distribution on PYTHONPATH): a strategy whose
    constructor raises KeyError and one whose Config raises TypeError are exit 3, not exit 2."""
    package = tmp_path / "site"
    package.mkdir()
    (package / "broken_plugin.py").write_text(textwrap.dedent("""
        from dataclasses import dataclass
        import numpy as np
        from clamber.hookspecs import hookimpl
        from clamber.interfaces import EdgeCost, Heuristic, StrategyConfig

        @dataclass
        class BuggyInitConfig(StrategyConfig):
            name: str = "buggy_init"

        class BuggyInit(Heuristic):
            Config = BuggyInitConfig
            def __init__(self, config, context):
                super().__init__(config, context)
                {}["bug"]
            def estimate(self, states):
                return np.zeros(len(states))

        @dataclass
        class BuggyConfigConfig(StrategyConfig):
            name: str = "buggy_config"
            def __post_init__(self):
                raise TypeError("bug in __post_init__")

        class BuggyConfig(EdgeCost):
            Config = BuggyConfigConfig
            def terms(self, transitions):
                return {"one": np.ones(len(transitions))}

        @hookimpl
        def clamber_heuristics():
            return {"buggy_init": BuggyInit}

        @hookimpl
        def clamber_edge_costs():
            return {"buggy_config": BuggyConfig}
    """))
    info = package / "broken_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[clamber.plugins]\nbroken = broken_plugin\n")
    env = {**os.environ, "PYTHONPATH": f"{package}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    for override in ("heuristic=buggy_init", "edge_cost=[buggy_config]"):
        result = subprocess.run([sys.executable, "-m", "clamber.app.cli", *plan_args(tmp_path, override)],
                                cwd=tmp_path, capture_output=True, text=True, timeout=120, env=env)
        detail = f"{override}: exit {result.returncode}\n{result.stderr}"
        assert result.returncode == 3, detail
        assert "clamber: error:" not in result.stderr, detail
        last = result.stderr.strip().splitlines()[-1]
        assert last.startswith("clamber: internal error"), detail
        assert ("KeyError" if "init" in override else "TypeError") in last, detail
        assert_nothing_written(tmp_path, "site")


def test_validate_an_invalid_json_file(tmp_path):
    bad = tmp_path / "broken.plan.json"
    bad.write_text('{"format": "clamber.plan/1", "stances": [')
    result = clamber("validate", str(bad), cwd=tmp_path)
    assert_input_error(result, "broken.plan.json", "JSON")
    assert_nothing_written(tmp_path, "broken.plan.json")


def test_validate_without_a_plan(tmp_path):
    assert_input_error(clamber("validate", cwd=tmp_path), "usage", "validate")


def test_unknown_command(tmp_path):
    assert_input_error(clamber("frobnicate", cwd=tmp_path), "frobnicate", "plan", "validate")


# --- the good paths ----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def flat_plan(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    folder = tmp_path_factory.mktemp("flat")
    result = clamber("plan", "env=flat", "time_limit=5", f"out={folder / 'p.json'}", f"plot={folder / 'p.png'}",
                     cwd=folder, timeout=180)
    return folder, result


def test_plan_on_flat_writes_the_plan_and_the_picture(flat_plan):
    folder, result = flat_plan
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    plan = json.loads((folder / "p.json").read_text())
    assert plan["format"] == "clamber.plan/1" and plan["status"] == "success"
    assert (folder / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_validate_accepts_the_plan_it_wrote(flat_plan):
    folder, result = flat_plan
    assert result.returncode == 0, result.stderr
    checked = clamber("validate", str(folder / "p.json"), cwd=folder)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "valid" in checked.stdout


def test_validate_accepts_the_valid_example(tmp_path):
    path = EXAMPLES / "walk_flat.plan.json"
    result = clamber("validate", str(path), cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr


def test_validate_rejects_the_floating_foot_example(tmp_path):
    path = EXAMPLES / "floating_foot.invalid.plan.json"
    result = clamber("validate", str(path), cwd=tmp_path)
    assert result.returncode == 1, result.stdout + result.stderr
    assert "Traceback" not in result.stderr
    assert "INVALID" in result.stdout
    assert any("stance 3" in line and "left_foot" in line for line in result.stdout.splitlines()), result.stdout
