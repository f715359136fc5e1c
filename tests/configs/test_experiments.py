"""Every experiment preset composes, names existing scenes, drives `clamber bench`, and survives any
one-strategy swap (its strategy options live in each group's own preset, not at the top level)."""
from __future__ import annotations

import importlib.resources
import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from clamber.app.bench import parse_args, run_bench
from clamber.app.cli import compose
from clamber.errors import InputError
from clamber.model.robot import CONF_DIR
from clamber.registry import GROUPS, LIST_GROUPS, build_registry
from clamber.scenes import SCENES

REGISTRY = build_registry()


def _config_dirs() -> list[Path]:
    """The core's conf/ and every plugin's (``pkg://`` search path entries)."""
    folders = [CONF_DIR]
    for entry in REGISTRY.searchpath():
        assert entry.startswith("pkg://"), entry
        folders.append(Path(str(importlib.resources.files(entry[len("pkg://"):]))))
    return folders


def _yaml_options(group: str) -> set[str]:
    return {p.stem for folder in _config_dirs() for p in (folder / group).glob("*.yaml")}


EXPERIMENTS = sorted(_yaml_options("experiment"))
#: every option of every strategy group: the registered strategies and the YAML presets of the group
GROUP_OPTIONS = {group: sorted(set(REGISTRY.names(group)) | _yaml_options(group)) for group in GROUPS}
#: swaps that do not compose, and why (none today)
INCOMPATIBLE: dict[tuple[str, str, str], str] = {}


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_composes_with_scenes_seeds_and_strategies(name: str) -> None:
    cfg, registry = compose([f"experiment={name}"])
    assert cfg.bench.scenes and all(scene in SCENES for scene in cfg.bench.scenes)
    seeds = cfg.bench.seeds
    expected_seeds = list(range(int(seeds))) if isinstance(seeds, int) else [int(seed) for seed in seeds]
    assert expected_seeds and min(expected_seeds) >= 0 and float(cfg.time_limit) > 0
    registry.get("heuristic", cfg.heuristic.name)
    options, _ = parse_args([f"experiment={name}"])
    assert options["scenes"] == list(cfg.bench.scenes)
    assert options["seeds"] == expected_seeds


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


def test_every_group_option_is_listed() -> None:
    """The swap test below covers the presets too (a typo in a preset's name would drop it silently)."""
    assert {"dijkstra_grid_ch5", "dijkstra_grid_ch6", "euclidean_ch6"} <= set(GROUP_OPTIONS["heuristic"])
    assert {"distance_ch5", "distance_ch6", "dynamics_ch6"} <= set(GROUP_OPTIONS["edge_cost"])
    assert "quasistatic_no_balance" in GROUP_OPTIONS["feasibility"] and "large_steps" in GROUP_OPTIONS["transition"]
    assert "ana_star_ch6" in GROUP_OPTIONS["search"]
    assert {"ch6_dynamic", "ch6_quasistatic_baseline", "ch4_random_surfaces"} <= set(EXPERIMENTS)


@pytest.fixture(scope="module")
def resolved() -> dict[str, dict]:
    """Every experiment's resolved config, as is."""
    return {name: OmegaConf.to_container(compose([f"experiment={name}"], registry=REGISTRY)[0])  # type: ignore[misc]
            for name in EXPERIMENTS}


@pytest.mark.parametrize("group", sorted(GROUP_OPTIONS))
@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_one_strategy_swap_of_an_experiment_composes(name: str, group: str, resolved) -> None:  # type: ignore[no-untyped-def]
    """``experiment=E group=option`` composes (the option's own config checked, no key left over from E's
    strategy) for every option of the group, and changes that group only."""
    failures = []
    for option in GROUP_OPTIONS[group]:
        value = f"[{option}]" if group in LIST_GROUPS else option
        if (name, group, option) in INCOMPATIBLE:
            continue
        try:
            cfg, _ = compose([f"experiment={name}", f"{group}={value}"], registry=REGISTRY)
        except InputError as exc:  # collect every failing swap, then report them together
            failures.append(f"{group}={value}: {exc}")
            continue
        swapped = OmegaConf.to_container(cfg)
        assert {k: v for k, v in swapped.items() if k != group} == \
            {k: v for k, v in resolved[name].items() if k != group}, f"{group}={value} changed other groups"
        names = [n["name"] for n in swapped[group].values()] if group in LIST_GROUPS else [swapped[group]["name"]]
        assert names and all(n in REGISTRY.names(group) for n in names), (group, value, names)
    assert failures == [], "\n".join(failures)


def test_the_issue_swap_composes_with_the_euclidean_defaults() -> None:
    """``experiment=ch6_dynamic heuristic=euclidean`` once failed with "Key 'w_xy' not in 'EuclideanConfig'"."""
    cfg, _ = compose(["experiment=ch6_dynamic", "heuristic=euclidean"], registry=REGISTRY)
    assert dict(cfg.heuristic) == {"name": "euclidean", "w_theta": 0.3, "w_step": 10.0, "step_max": None,
                                   "goal_heading": None, "admissible": True}
    assert cfg.edge_cost.dynamics.w_dyn == 0.1 and cfg.search.epsilon == 0.1  # the rest of the experiment stays


def test_an_experiment_resolves_as_before_the_presets_moved() -> None:
    """ch6_dynamic's strategy options, as they were set at the top level before they moved into presets."""
    cfg, _ = compose(["experiment=ch6_dynamic"], registry=REGISTRY)
    assert (cfg.search.name, cfg.search.epsilon) == ("ana_star", 0.1)
    assert (cfg.heuristic.name, cfg.heuristic.w_xy, cfg.heuristic.w_step) == ("dijkstra_grid", 1.0, 3.0)
    assert dict(cfg.edge_cost.dynamics) == {"name": "dynamics", "w_xy": 1.0, "w_step": 3.0, "w_dyn": 0.1,
                                            "models": None}
    assert cfg.feasibility.quasistatic.balance is False and list(cfg.feasibility) == ["quasistatic", "dynamics"]
