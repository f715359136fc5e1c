"""Plugins for real: entry points, versions, duplicates, broken plugins, blocking, presets."""
from __future__ import annotations

import os
import subprocess
import sys
import types
from pathlib import Path

import pluggy
import pytest

from clamber import hookspecs
from clamber.app.cli import compose
from clamber.errors import InputError
from clamber.hookspecs import hookimpl
from clamber.registry import Registry, build_registry

CLAMBER = [sys.executable, "-m", "clamber.app.cli"]


def _run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:  # type: ignore[type-arg]
    return subprocess.run([*CLAMBER, *args], capture_output=True, text=True, env={**os.environ, **(env or {})})


def test_third_party_plugin_is_listed_with_version_and_strategies() -> None:
    result = _run("plugins")
    assert result.returncode == 0
    assert "example 0.1.0" in result.stdout
    assert "heuristic: straight_line" in result.stdout and "edge_cost: tilt" in result.stdout
    dynamics = result.stdout.split("clamber_dynamics ", 1)[1].split("\nclamber", 1)[0]
    assert "\n  datagen: dynamics\n" in dynamics  # the data kind it registers, under its plugin


def test_autoload_can_be_disabled_and_plugins_blocked() -> None:
    assert "straight_line" not in build_registry(autoload=False).names("heuristic")
    assert "straight_line" not in build_registry(block=["example"]).names("heuristic")
    result = _run("plugins", env={"CLAMBER_DISABLE_PLUGIN_AUTOLOAD": "1"})
    assert "example" not in result.stdout and "clamber.builtin" in result.stdout
    assert "clamber_kinematics" not in result.stdout  # disabled autoload keeps the core's own entry point only
    with pytest.raises(InputError, match="straight_line"):
        compose(["plugins.block=[example]", "heuristic=straight_line"])


def test_plugin_heuristic_plans_and_preset_from_its_searchpath() -> None:
    cfg, _ = compose(["heuristic=straight_line_greedy"])
    assert cfg.heuristic.name == "straight_line" and cfg.heuristic.weight == 3.0


def test_duplicate_strategy_names_name_both_plugins() -> None:
    duplicate = types.ModuleType("rogue_plugin")

    from clamber.builtin.distance.euclidean import Euclidean as Builtin

    @hookimpl
    def clamber_heuristics():  # type: ignore[no-untyped-def]
        return {"euclidean": Builtin}

    duplicate.clamber_heuristics = clamber_heuristics  # type: ignore[attr-defined]
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    import clamber.builtin

    manager.register(clamber.builtin, name="clamber.builtin")
    manager.register(duplicate, name="rogue_plugin")
    with pytest.raises(InputError) as error:
        Registry(manager)
    assert "clamber.builtin" in str(error.value) and "rogue_plugin" in str(error.value)


def test_broken_plugin_is_reported_and_the_others_still_load(tmp_path: Path) -> None:
    dist = tmp_path / "broken_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[clamber.plugins]\nbroken = no_such_module_for_clamber\n")
    env = {"PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    result = _run("plugins", env=env)
    assert result.returncode == 0
    assert "broken (failed to load: ModuleNotFoundError" in result.stdout
    assert "plugin 'broken' failed to load" in result.stderr
    assert "example 0.1.0" in result.stdout and "clamber.builtin" in result.stdout


def test_broken_builtin_plugin_is_reported_and_the_others_still_work(tmp_path: Path) -> None:
    """clamber_kinematics loads from its entry point like a third party's: when its module cannot import
    (here a copy that fails as a missing dependency would) it is reported, and the rest still plans."""
    shadow = tmp_path / "clamber_kinematics"
    shadow.mkdir()
    (shadow / "__init__.py").write_text("raise ImportError(\"No module named 'placo'\")\n")
    env = {"PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    listed = _run("plugins", env=env)
    assert listed.returncode == 0, listed.stderr
    assert "clamber_kinematics (failed to load: ImportError: No module named 'placo')" in listed.stdout
    assert "plugin 'clamber_kinematics' failed to load" in listed.stderr
    assert "clamber_dynamics 0.1.0" in listed.stdout and "example 0.1.0" in listed.stdout
    assert "feasibility: quasistatic" in listed.stdout
    helptext = _run("--help", env=env)
    assert helptext.returncode == 0 and "datagen" in helptext.stdout and " motion " not in helptext.stdout
    motion = _run("motion", "plan.json", env=env)
    assert motion.returncode == 2 and "unknown command 'motion'" in motion.stderr
    plan = _run("plan", "env=flat", "search.stop_at_first=true", "time_limit=20", "progress=false",
                f"out={tmp_path / 'plan.json'}", "plot=null", env=env)
    assert plan.returncode == 0, plan.stderr


def test_plugin_whose_registration_fails_is_reported_and_skipped(capsys) -> None:  # type: ignore[no-untyped-def]
    """A registration hook that raises (a dependency imported there is missing) marks that plugin broken,
    drops all it offered (its options too) and unregisters it; the core's strategies stay."""
    from clamber.builtin.distance.euclidean import Euclidean

    half = types.ModuleType("half_plugin")

    @hookimpl
    def clamber_edge_costs():  # type: ignore[no-untyped-def]
        raise ModuleNotFoundError("No module named 'torch'")

    @hookimpl
    def clamber_heuristics():  # type: ignore[no-untyped-def]
        class Other(Euclidean):
            pass
        return {"other": Other}

    half.clamber_edge_costs = clamber_edge_costs  # type: ignore[attr-defined]
    half.clamber_heuristics = clamber_heuristics  # type: ignore[attr-defined]
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    import clamber.builtin

    manager.register(clamber.builtin, name="clamber.builtin")
    manager.register(half, name="half_plugin")
    registry = Registry(manager)
    assert registry.broken == {"half_plugin": "ModuleNotFoundError: No module named 'torch'"}
    assert not manager.has_plugin("half_plugin")
    assert registry.names("heuristic") == ["dijkstra_grid", "euclidean", "foothold_grid"]
    assert "plugin 'half_plugin' failed to load" in capsys.readouterr().err


def test_plugin_options_are_checked_top_level_keys() -> None:
    """The kinematics plugin's motion= arrives through clamber_config_options and is checked (its
    dataclass's __post_init__) when the config is composed; without the plugin it is no key of the config."""
    cfg, _ = compose(["motion=true"])
    assert cfg.motion is True
    cfg, _ = compose(["motion={dt:0.1}"])
    assert cfg.motion == {"dt": 0.1}
    with pytest.raises(InputError, match="motion='sometimes': expected true, false or a mapping"):
        compose(["motion=sometimes"])
    with pytest.raises(InputError, match="motion.dt=-1: must be a positive number"):
        compose(["motion={dt:-1}"])
    with pytest.raises(InputError, match="motion"):
        compose(["plugins.block=[clamber_kinematics]", "motion=true"])
    cfg, _ = compose(["plugins.block=[clamber_kinematics]"])
    assert "motion" not in cfg
