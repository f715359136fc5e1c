"""A matrix over strategy combinations, each case with the outcome it must have, each plan validated.

- the default pipeline and every one-component swap (every registered strategy of every group, and
  every feasibility set) on a short walk: each must succeed, and ``clamber validate`` must pass;
- the full product (every search × heuristic × edge cost × feasibility set × planner) on a shorter
  walk, in CI: fast because the scene needs one or two steps, ANA* stops at its first solution and the
  expansions are capped.

Feasibility *sets* always include ``quasistatic``: its footprint, reach and collision tests are what
keeps the transition model's candidates physical (``kinematics`` alone accepts a stance with the legs
crossed, which the validator's reach check rightly rejects). Every combination composes and goes
together: the learned-dynamics strategies under plain ``pfs`` record no CoM of their own (only
``pfs_dynamic``, whose whole-sequence optimization verifies it, does), so their plans validate too.
"""
from __future__ import annotations

import copy
import functools
import itertools
from pathlib import Path

import pytest
import yaml
from omegaconf import OmegaConf

from clamber.app.cli import compose, run_plan
from clamber.app.compose import build_planner, load_env, robot_of
from clamber.formats.plan import plan_document
from clamber.interfaces import SearchLimits
from clamber.registry import LIST_GROUPS, build_registry
from clamber.scenes import scene_document
from clamber.validate import validate_plan

REGISTRY = build_registry()
DEFAULTS = {"search": "ana_star", "heuristic": "euclidean", "edge_cost": "distance",
            "feasibility": "quasistatic", "transition": "contact_projection", "planner": "pfs"}
FEASIBILITY_SETS = ["quasistatic", *(f"quasistatic,{name}" for name in REGISTRY.names("feasibility")
                                     if name != "quasistatic")]
#: planners that reuse a plan library (planner=ra, pfs_ra) stay out of the matrix: a library of 2-4 m random-surface
#: plans has nothing for these short walks (tests/unit/test_library_planners.py and test_library_race.py test them)
PLANNERS = [name for name in REGISTRY.names("planner")
            if "plan_library" not in getattr(REGISTRY.get("planner", name).cls, "components", ())]


def _walk(tmp_path_factory, goal_x: float) -> str:  # type: ignore[no-untyped-def]
    """The SPEC example scene (flat ground, a wall for palms) with the goal ``goal_x`` m ahead."""
    document = scene_document("walk_flat_with_wall")
    document["goal"]["position"] = [goal_x, 0.0, 0.0]
    path = Path(tmp_path_factory.mktemp("matrix")) / f"walk_{goal_x}.yaml"
    path.write_text(yaml.safe_dump(document))
    return str(path)


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory) -> str:  # type: ignore[no-untyped-def]
    """Goal 0.6 m ahead (2-3 steps): small enough for A* with the Euclidean heuristic."""
    return _walk(tmp_path_factory, 0.6)


@pytest.fixture(scope="module")
def one_step_walk(tmp_path_factory) -> str:  # type: ignore[no-untyped-def]
    """Goal 0.35 m ahead (radius 0.2): one or two steps, for the full product."""
    return _walk(tmp_path_factory, 0.35)


def _overrides(choice: dict[str, str]) -> list[str]:
    return [f"{g}=[{n}]" if g in LIST_GROUPS else f"{g}={n}" for g, n in choice.items()]


def _stop_early(choice: dict[str, str]) -> list[str]:
    return ["search.stop_at_first=true"] if choice["search"] == "ana_star" else []


def _assert_success_and_valid(choice: dict[str, str], scene: str, tmp_path, max_expansions: int) -> None:  # type: ignore[no-untyped-def]
    cfg, registry = compose([*_overrides(choice), f"env={scene}", f"out={tmp_path / 'plan.json'}", "plot=null",
                             "time_limit=60", f"max_expansions={max_expansions}", "progress=false",
                             *_stop_early(choice)], registry=REGISTRY)
    code, document = run_plan(cfg, registry, quiet=True)
    assert document["status"] == "success", document.get("message")
    report = validate_plan(document, load_env(scene))
    assert report.ok, report.summary()
    assert code == 0 and document["stats"]["validation"] == "passed"


SWAPS = [dict(DEFAULTS)] + [{**DEFAULTS, group: name} for group in DEFAULTS
                            for name in (FEASIBILITY_SETS if group == "feasibility" else
                                         PLANNERS if group == "planner" else REGISTRY.names(group))
                            if name != DEFAULTS[group]]


@pytest.mark.parametrize("choice", SWAPS, ids=lambda c: "-".join(c.values()))
def test_default_and_one_component_swaps_succeed_and_validate(choice: dict[str, str], short_walk: str,
                                                              tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Every case: status ``success`` (the walk is on flat ground, every strategy can plan it), valid plan."""
    _assert_success_and_valid(choice, short_walk, tmp_path, max_expansions=2000)


#: planner=segmented rebuilds these same strategies for each segment (a heuristic's grid per segment goal), 1-3 s
#: a case: it runs in the one-component swaps only (its 146 product cases all passed once, 8 min on the 2-core VM)
PRODUCT_PLANNERS = [name for name in PLANNERS if name != "segmented"]
PRODUCT = [dict(zip(DEFAULTS, values)) for values in itertools.product(
    REGISTRY.names("search"), REGISTRY.names("heuristic"), REGISTRY.names("edge_cost"), FEASIBILITY_SETS,
    REGISTRY.names("transition"), PRODUCT_PLANNERS)]


@functools.cache
def _base() -> dict:
    return OmegaConf.to_container(compose(["plot=null", "progress=false"], registry=REGISTRY)[0])  # type: ignore[return-value]


def _structured(choice: dict[str, str]) -> dict:
    """The config Hydra composes for ``choice`` (each group: its strategy's Config defaults), built without
    a Hydra composition per case (0.25 s each); ``test_structured_equals_composed`` shows it is the same."""
    base = copy.deepcopy(_base())
    for group, value in choice.items():
        nodes = {name: OmegaConf.to_container(OmegaConf.structured(REGISTRY.get(group, name).cls.Config))
                 for name in value.split(",")}
        base[group] = nodes if group in LIST_GROUPS else nodes[value]  # type: ignore[index]
    return base  # type: ignore[return-value]


def test_structured_equals_composed() -> None:
    choice = {**DEFAULTS, "search": "weighted_astar", "heuristic": "dijkstra_grid",
              "feasibility": FEASIBILITY_SETS[-1], "planner": PLANNERS[-1]}
    composed, _ = compose([*_overrides(choice), "plot=null", "progress=false"], registry=REGISTRY)
    assert _structured(choice) == OmegaConf.to_container(composed)


@pytest.mark.parametrize("choice", PRODUCT, ids=lambda c: "-".join(c.values()))
def test_full_product_succeeds_and_validates(choice: dict[str, str], one_step_walk: str) -> None:
    """Every combination plans the one-step walk (``success``) and the plan is valid."""
    cfg = OmegaConf.create(_structured(choice))
    if choice["search"] == "ana_star":
        cfg.search.stop_at_first = True
    environment = load_env(one_step_walk)
    robot = robot_of(cfg)
    outcome = build_planner(cfg, REGISTRY, environment, robot).plan(SearchLimits(time_limit=30.0, max_expansions=150))
    config = OmegaConf.to_container(cfg, resolve=True)
    document = plan_document(outcome, environment, robot, config)  # type: ignore[arg-type]
    REGISTRY.manager.hook.clamber_plan_finished(document=document, environment=environment, robot=robot,
                                                config=config)
    assert outcome.status == "success", (outcome.status, outcome.stats)
    report = validate_plan(document, environment, robot)
    assert report.ok, report.summary()
