"""A matrix over plugin combinations: the default pipeline and every one-component swap, each plan validated.

The full product of all strategies runs under the ``slow`` marker (``pytest -m slow``).
"""
from __future__ import annotations

import itertools

import pytest

from clamber.app.cli import compose, run_plan
from clamber.app.compose import load_env
from clamber.registry import LIST_GROUPS, build_registry
from clamber.validate import validate_plan

REGISTRY = build_registry()
DEFAULTS = {"search": "ana_star", "heuristic": "euclidean", "edge_cost": "distance",
            "feasibility": "quasistatic", "transition": "contact_projection", "planner": "pfs"}


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> str:  # type: ignore[no-untyped-def]
    """The SPEC example scene (flat ground, a wall for palms) with the goal 0.6 m ahead: small enough for A*."""
    import yaml

    from clamber.scenes import scene_document

    document = scene_document("walk_flat_with_wall")
    document["goal"]["position"] = [0.6, 0.0, 0.0]
    path = tmp_path_factory.mktemp("matrix") / "short_walk.yaml"
    path.write_text(yaml.safe_dump(document))
    return str(path)


def _overrides(choice: dict[str, str]) -> list[str]:
    return [f"{g}=[{n}]" if g in LIST_GROUPS else f"{g}={n}" for g, n in choice.items()]


def _plan_and_validate(choice: dict[str, str], scene: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    extra = ["search.stop_at_first=true"] if choice["search"] == "ana_star" else []
    cfg, registry = compose([*_overrides(choice), f"env={scene}", f"out={tmp_path / 'plan.json'}", "plot=null",
                             "time_limit=60", "max_expansions=2000", "progress=false", *extra])
    code, document = run_plan(cfg, registry, quiet=True)
    assert document["status"] in ("success", "no_plan")
    report = validate_plan(document, load_env(scene))
    assert report.ok, report.summary()
    if choice["feasibility"] == "quasistatic":
        assert code == 0, document["message"]


SWAPS = [dict(DEFAULTS)] + [{**DEFAULTS, group: name} for group in DEFAULTS for name in REGISTRY.names(group)
                            if name != DEFAULTS[group]]


@pytest.mark.parametrize("choice", SWAPS, ids=lambda c: "-".join(c.values()))
def test_default_and_one_component_swaps(choice: dict[str, str], scene: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    _plan_and_validate(choice, scene, tmp_path)


PRODUCT = [dict(zip(DEFAULTS, values)) for values in itertools.product(*(REGISTRY.names(g) for g in DEFAULTS))]


@pytest.mark.slow
@pytest.mark.parametrize("choice", PRODUCT, ids=lambda c: "-".join(c.values()))
def test_full_product(choice: dict[str, str], scene: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    _plan_and_validate(choice, scene, tmp_path)
