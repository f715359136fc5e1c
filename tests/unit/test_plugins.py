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


def test_autoload_can_be_disabled_and_plugins_blocked() -> None:
    assert "straight_line" not in build_registry(autoload=False).names("heuristic")
    assert "straight_line" not in build_registry(block=["example"]).names("heuristic")
    result = _run("plugins", env={"CLAMBER_DISABLE_PLUGIN_AUTOLOAD": "1"})
    assert "example" not in result.stdout and "clamber.builtin" in result.stdout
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
