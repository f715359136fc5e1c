"""Every experiment preset composes, names existing scenes, and drives `clamber bench`."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from clamber.app.bench import parse_args, run_bench
from clamber.app.cli import compose
from clamber.model.robot import CONF_DIR
from clamber.scenes import SCENES

EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_composes_with_scenes_seeds_and_strategies(name: str) -> None:
    cfg, registry = compose([f"experiment={name}"])
    assert cfg.bench.scenes and all(scene in SCENES for scene in cfg.bench.scenes)
    assert int(cfg.bench.seeds) > 0 and float(cfg.time_limit) > 0
    registry.get("heuristic", cfg.heuristic.name)
    options, _ = parse_args([f"experiment={name}"])
    assert options["scenes"] == list(cfg.bench.scenes)
    assert options["seeds"] == list(range(int(cfg.bench.seeds)))


def test_bench_runs_an_experiment(tmp_path: Path) -> None:
    out = tmp_path / "results"
    code = run_bench(["experiment=ch6_quasistatic_baseline", "scenes=[rubble_field]", "seeds=1",
                      "time_limit=3", f"out_dir={out}", "warmup=false"])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    assert results["config"]["heuristic"]["name"] == "dijkstra_grid"
    assert (out / "results.md").exists() and (out / "results.png").exists()


def test_bench_sweeps_over_strategies(tmp_path: Path) -> None:
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "clamber.app.cli", "bench", "-m", "heuristic=euclidean,dijkstra_grid",
                             "scenes=[walk_flat_with_wall]", "seeds=1", "time_limit=2",
                             f"hydra.sweep.dir={tmp_path / 'sweep'}"], cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    heuristics = {json.loads(p.read_text())["config"]["heuristic"]["name"]
                  for p in (tmp_path / "sweep").glob("*/bench/results.json")}
    assert heuristics == {"euclidean", "dijkstra_grid"}
