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


#: the outcome of each option on walk_flat_with_wall (goal 1.2 m ahead) within 300 expansions, when it is
#: not ``success``: (status, end reason, why)
EXPECTED = {
    ("search", "astar"): ("no_plan", "expansion_limit",
                          "A* proves optimality: with the Euclidean heuristic (w_step = 10 per step, admissible) "
                          "it expands every state cheaper than the goal, more than 300 over 1.2 m"),
    ("planner", "ra"): ("library_exhausted", None,
                        "RA alone reuses the shipped library, whose plans cross 2-4 m of random surfaces; none "
                        "fits a goal 1.2 m ahead (planner=pfs_ra plans it: PFS wins the race)"),
}


def _overrides(group: str, name: str) -> list[str]:
    """One option swapped in; checkers join the quasistatic one (its footprint, reach and collision tests keep
    the candidates physical; see tests/combos/test_matrix.py)."""
    if group == "feasibility":
        overrides = [f"feasibility=[{','.join(dict.fromkeys(['quasistatic', name]))}]"]
    else:
        overrides = [f"{group}=[{name}]" if group in LIST_GROUPS else f"{group}={name}"]
    if group != "search" or name == "ana_star":
        overrides.append("search.stop_at_first=true")  # the first solution is what this test checks
    return overrides


@pytest.mark.parametrize(("group", "name"), OPTIONS)
def test_every_option_composes_builds_and_plans(group: str, name: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from omegaconf import OmegaConf

    from clamber.formats.plan import plan_document
    from clamber.validate import validate_plan

    cfg, registry = compose([*_overrides(group, name), "env=walk_flat_with_wall"])
    environment, robot = load_env("walk_flat_with_wall"), robot_of(cfg)
    planner = build_planner(cfg, registry, environment, robot)
    outcome = planner.plan(SearchLimits(time_limit=20.0, max_expansions=300))
    status, reason, _why = EXPECTED.get((group, name), ("success", None, ""))
    assert outcome.status == status, outcome.stats
    if reason is not None:
        assert outcome.stats["end_reason"] == reason
    if status == "success":
        config = OmegaConf.to_container(cfg, resolve=True)
        document = plan_document(outcome, environment, robot, config)  # type: ignore[arg-type]
        registry.manager.hook.clamber_plan_finished(document=document, environment=environment, robot=robot,
                                                    config=config)
        report = validate_plan(document, environment, robot)
        assert report.ok, report.summary()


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
    with pytest.raises(InputError, match="^time_limit must be > 0, got -1$"):
        compose(["time_limit=-1", f"out={tmp_path / 'p.json'}", "plot=null"])
    assert not (tmp_path / "p.json").exists()


def test_run_plan_checks_a_config_composed_elsewhere(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A sweep job's config comes from hydra.main, not from compose(): run_plan checks it too."""
    from omegaconf import open_dict

    cfg, registry = compose([f"out={tmp_path / 'p.json'}", "plot=null"])
    with open_dict(cfg):
        cfg.edge_cost.distance.w_step = -20
    with pytest.raises(InputError, match="^edge_cost.distance.w_step must be ≥ 0, got -20$"):
        run_plan(cfg, registry)
    assert not (tmp_path / "p.json").exists()
