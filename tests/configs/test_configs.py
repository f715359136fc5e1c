"""Every strategy option composes through Hydra and builds; bad names say what exists."""
from __future__ import annotations

import pytest

from clamber.app.cli import compose, run_plan
from clamber.app.compose import build_planner, load_env, robot_of
from clamber.errors import InputError
from clamber.interfaces import SearchLimits
from clamber.registry import LIST_GROUPS, build_registry

REGISTRY = build_registry()
OPTIONS = [(group, name) for group in REGISTRY.strategies for name in REGISTRY.names(group)]


@pytest.mark.parametrize(("group", "name"), OPTIONS)
def test_every_option_composes_builds_and_plans(group: str, name: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    value = f"[{name}]" if group in LIST_GROUPS else name
    cfg, registry = compose([f"{group}={value}", "env=walk_flat_with_wall"])
    planner = build_planner(cfg, registry, load_env("walk_flat_with_wall"), robot_of(cfg))
    outcome = planner.plan(SearchLimits(time_limit=20.0, max_expansions=300))
    assert outcome.status in ("success", "no_plan")


def test_dataclass_options_override_without_yaml() -> None:
    cfg, _ = compose(["heuristic=dijkstra_grid", "heuristic.resolution=0.1", "search.epsilon=0.1"])
    assert cfg.heuristic.name == "dijkstra_grid" and cfg.heuristic.resolution == 0.1
    assert cfg.search.epsilon == 0.1


@pytest.mark.parametrize("override", ["heuristic=nope", "search=nope", "edge_cost=nope"])
def test_unknown_name_lists_available(override: str) -> None:
    group = override.split("=")[0]
    with pytest.raises(InputError) as error:
        compose([override])
    message = str(error.value)
    assert "\n" not in message
    for name in REGISTRY.names(group):
        assert name in message


def test_unknown_option_is_an_input_error() -> None:
    with pytest.raises(InputError) as error:
        compose(["heuristic.no_such_option=1"])
    assert "no_such_option" in str(error.value)


def test_negative_time_limit_rejected_before_planning(tmp_path) -> None:  # type: ignore[no-untyped-def]
    cfg, registry = compose(["time_limit=-1", f"out={tmp_path / 'p.json'}", "plot=null"])
    with pytest.raises(InputError, match="time_limit"):
        run_plan(cfg, registry)
    assert not (tmp_path / "p.json").exists()
