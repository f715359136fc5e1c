"""Declared option ranges: one mechanism for strategy configs, the top-level keys and command options.

A ``Config`` field declares its range with :func:`option`::

    @dataclass
    class Config(StrategyConfig):
        name: str = "distance"
        w_step: float = option(10.0, ge=0)           # Eq. 4.4 step weight: never negative
        resolution: float = option(0.1, gt=0)        # a grid cell: never zero

The registry checks every value against its field's :class:`Bounds` before any
strategy is built (:func:`check_fields`); a value out of range is an
:class:`~clamber.errors.InputError` naming the key, e.g.
``edge_cost.distance.w_step must be ≥ 0, got -20``. Every ``float`` must be
finite (NaN is never a weight, a length or a time) unless its field says
``finite=False``; the bounds of a list field hold for each element.
"""
from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from clamber.errors import InputError

#: key of a dataclass field's metadata that holds its :class:`Bounds`
BOUNDS_KEY = "clamber.bounds"


@dataclass(frozen=True)
class Bounds:
    """The admissible values of one option: closed/open numeric bounds, a choice set, finiteness."""

    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: tuple[Any, ...] | None = None
    finite: bool = True

    def check(self, key: str, value: Any) -> None:
        """Raise :class:`InputError` naming ``key`` unless ``value`` (or each element of a list) is admissible."""
        if isinstance(value, (list, tuple)):
            for index, item in enumerate(value):
                self.check(f"{key}[{index}]", item)
            return
        if self.choices is not None and value not in self.choices:
            raise InputError(f"{key} must be one of {list(self.choices)}, got {value!r}")
        if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
            return
        if math.isnan(value) or (self.finite and math.isinf(value)):
            raise InputError(f"{key} must be a finite number, got {value!r}")
        for bound, holds, sign in ((self.ge, value >= (self.ge or 0), "≥"), (self.gt, value > (self.gt or 0), ">"),
                                   (self.le, value <= (self.le or 0), "≤"), (self.lt, value < (self.lt or 0), "<")):
            if bound is not None and not holds:
                raise InputError(f"{key} must be {sign} {_number(bound)}, got {_number(value)}")


def _number(value: float) -> str:
    return str(int(value)) if isinstance(value, float) and value.is_integer() else str(value)


def option(default: Any, *, ge: float | None = None, gt: float | None = None, le: float | None = None,
           lt: float | None = None, choices: Iterable[Any] | None = None, finite: bool = True) -> Any:
    """A dataclass field with a declared range (see the module docstring).

    A list default becomes a ``default_factory`` (a fresh list per config).
    """
    bounds = Bounds(ge, gt, le, lt, None if choices is None else tuple(choices), finite)
    metadata = {BOUNDS_KEY: bounds}
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def bounds_of(field: dataclasses.Field) -> Bounds:  # type: ignore[type-arg]
    """A field's declared :class:`Bounds`; an undeclared field only has to be finite."""
    return field.metadata.get(BOUNDS_KEY, Bounds())


def check_booleans(config_cls: type, mapping: Mapping[str, Any], prefix: str) -> None:
    """Refuse a boolean for a number and a non-boolean for a flag, which OmegaConf would convert
    (``w_step=true`` as 1.0, ``palms=3`` as true); keys are ``prefix.field``."""
    hints = typing.get_type_hints(config_cls)
    for name, value in mapping.items():
        if name not in hints:
            continue
        kinds = set(typing.get_args(hints[name])) - {type(None)} or {hints[name]}
        elements = {a for k in kinds if typing.get_origin(k) is list for a in typing.get_args(k)}
        key = f"{prefix}.{name}" if prefix else name
        if kinds == {bool} and value is not None and not isinstance(value, bool):
            raise InputError(f"{key} must be true or false, got {value!r}")
        numeric = kinds & {int, float} or elements & {int, float}
        items = value if isinstance(value, (list, tuple)) else [value]
        if numeric and any(isinstance(item, bool) for item in items):
            raise InputError(f"{key} must be a number, got {value!r}")


def check_fields(config: Any, prefix: str) -> None:
    """Check every field of the dataclass instance ``config`` against its bounds; keys are ``prefix.field``."""
    for field in dataclasses.fields(config):
        key = f"{prefix}.{field.name}" if prefix else field.name
        bounds_of(field).check(key, getattr(config, field.name))


__all__ = ["Bounds", "option", "bounds_of", "check_fields", "check_booleans", "BOUNDS_KEY"]
