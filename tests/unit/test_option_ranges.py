"""Every strategy option has a type and a range, checked by Registry.make_config before planning.

The ranges are declared on the Config dataclasses with :func:`clamber.interfaces.options.option`;
every float must be finite. These tests walk every registered strategy, so a third party's
strategy (the example plugin's, when installed) is held to the same checks.
"""
from __future__ import annotations

import dataclasses
import math
import re
import typing

import pytest

from clamber.errors import InputError
from clamber.interfaces.options import Bounds, bounds_of, option
from clamber.registry import LIST_GROUPS, build_registry

REGISTRY = build_registry()
STRATEGIES = [(group, name) for group in REGISTRY.strategies for name in REGISTRY.names(group)]


def _key(group: str, name: str) -> str:
    return f"{group}.{name}" if group in LIST_GROUPS else group


def _numeric_fields(group: str, name: str) -> list[tuple[dataclasses.Field, type]]:  # type: ignore[type-arg]
    config = REGISTRY.get(group, name).cls.Config
    hints = typing.get_type_hints(config)
    found = []
    for field in dataclasses.fields(config):
        hint = hints[field.name]
        kinds = {a for a in typing.get_args(hint) if a is not type(None)} or {hint}
        for kind in (int, float):
            if kind in kinds or any(typing.get_origin(k) is list and typing.get_args(k) == (kind,) for k in kinds):
                found.append((field, kind))
    return found


NUMERIC = [(g, n, f, k) for g, n in STRATEGIES for f, k in _numeric_fields(g, n)]
BOUNDED = [(g, n, f, k) for g, n, f, k in NUMERIC
           if any(v is not None for v in (bounds_of(f).ge, bounds_of(f).gt, bounds_of(f).le, bounds_of(f).lt))]


@pytest.mark.parametrize(("group", "name"), STRATEGIES)
def test_the_defaults_are_in_range(group: str, name: str) -> None:
    config = REGISTRY.make_config(group, {"name": name})
    assert config.name == name


@pytest.mark.parametrize(("group", "name", "field", "kind"), NUMERIC,
                         ids=[f"{g}.{n}.{f.name}" for g, n, f, _ in NUMERIC])
def test_nan_and_infinity_are_refused_naming_the_key(group: str, name: str, field, kind: type) -> None:  # type: ignore[no-untyped-def]
    key = f"{_key(group, name)}.{field.name}"
    listed = typing.get_origin(typing.get_type_hints(REGISTRY.get(group, name).cls.Config)[field.name]) is list
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(InputError) as info:
            REGISTRY.make_config(group, {"name": name, field.name: [bad] if listed else bad})
        message = str(info.value)
        assert message.startswith(key), message
        assert "\n" not in message


@pytest.mark.parametrize(("group", "name", "field", "kind"), BOUNDED,
                         ids=[f"{g}.{n}.{f.name}" for g, n, f, _ in BOUNDED])
def test_a_value_out_of_the_declared_range_is_refused(group: str, name: str, field, kind: type) -> None:  # type: ignore[no-untyped-def]
    bounds = bounds_of(field)
    lower = bounds.ge if bounds.ge is not None else bounds.gt
    upper = bounds.le if bounds.le is not None else bounds.lt
    listed = typing.get_origin(typing.get_type_hints(REGISTRY.get(group, name).cls.Config)[field.name]) is list
    key = f"{_key(group, name)}.{field.name}" + ("[0]" if listed else "")
    outside = []
    if lower is not None:
        outside.append(lower - 1 if bounds.ge is not None else lower)
    if upper is not None:
        outside.append(upper + 1 if bounds.le is not None else upper)
    for value in outside:
        value = kind(value)
        with pytest.raises(InputError, match=rf"^{re.escape(key)} must be [≥>≤<] "):
            REGISTRY.make_config(group, {"name": name, field.name: [value] if listed else value})


def test_weights_and_resolutions_of_the_builtin_strategies_declare_their_ranges() -> None:
    """The issue's cases: negative weights and zero resolutions are bad input."""
    cases = {("edge_cost", "distance", "w_step"): -20, ("edge_cost", "distance", "w_theta"): -1,
             ("heuristic", "euclidean", "w_step"): -1, ("heuristic", "dijkstra_grid", "resolution"): 0,
             ("heuristic", "dijkstra_grid", "heading_bins"): 0, ("heuristic", "dijkstra_grid", "w_xy"): -1,
             ("search", "ana_star", "epsilon"): 1, ("search", "weighted_astar", "weight"): 0.5,
             ("transition", "contact_projection", "snap_max"): -0.1}
    for (group, name, field), value in cases.items():
        with pytest.raises(InputError, match=rf"^{_key(group, name)}\.{field} must be "):
            REGISTRY.make_config(group, {"name": name, field: value})
    message = ""
    try:
        REGISTRY.make_config("edge_cost", {"name": "distance", "w_step": -20})
    except InputError as exc:
        message = str(exc)
    assert message == "edge_cost.distance.w_step must be ≥ 0, got -20"


def test_a_wrong_type_names_the_key() -> None:
    with pytest.raises(InputError, match=r"^edge_cost\.distance\.w_step: .*'abc'"):
        REGISTRY.make_config("edge_cost", {"name": "distance", "w_step": "abc"})
    with pytest.raises(InputError, match=r"^heuristic\.heading_bins: .*1\.5"):
        REGISTRY.make_config("heuristic", {"name": "dijkstra_grid", "heading_bins": 1.5})


def test_option_declares_bounds_and_fresh_list_defaults() -> None:
    @dataclasses.dataclass
    class Config:
        a: float = option(1.0, gt=0, le=2)
        b: list[float] = option([1.0, 2.0], ge=0)
        c: str = option("x", choices=("x", "y"))
        d: float = option(math.inf, ge=0, finite=False)

    first, second = Config(), Config()
    assert first.b == [1.0, 2.0] and first.b is not second.b
    fields = {f.name: bounds_of(f) for f in dataclasses.fields(Config)}
    assert fields["a"] == Bounds(gt=0, le=2)
    fields["a"].check("a", 2.0)
    fields["d"].check("d", math.inf)
    with pytest.raises(InputError, match=r"^a must be ≤ 2, got 2\.5$"):
        fields["a"].check("a", 2.5)
    with pytest.raises(InputError, match=r"^b\[1\] must be ≥ 0, got -1$"):
        fields["b"].check("b", [1.0, -1.0])
    with pytest.raises(InputError, match=r"^c must be one of \['x', 'y'\], got 'z'$"):
        fields["c"].check("c", "z")
    with pytest.raises(InputError, match=r"^d must be a finite number, got nan$"):
        fields["d"].check("d", math.nan)
