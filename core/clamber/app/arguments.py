"""One parser for the ``key=value`` arguments of every command (plan, validate, bench, plugin commands).

Values are read with Hydra's override grammar (``OverridesParser``), the one
``clamber plan`` uses, so ``n=1e5``, ``seeds=[0,1]``, ``out=null`` and quoting
mean the same everywhere. A command declares its options as :class:`Option`
(type, default and the same :class:`~clamber.interfaces.options.Bounds` as
strategy configs) and gets them checked, or a one-line
:class:`~clamber.errors.InputError` naming the command and the key::

    OPTIONS = {"n": Option(20000, int, gt=0), "out": Option("data/dynamics", str),
               "backend": Option("loky", str, choices=("loky", "ray"))}
    args = parse_arguments(argv, OPTIONS, command="datagen dynamics")
    args.options["n"]          # an int > 0
    args.positional            # tokens without '=' (at most ``positional``)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

from clamber.errors import InputError
from clamber.interfaces.options import Bounds

#: kinds an option value may have; ``list`` takes a Hydra list ``[a,b]`` (or one value, as a 1-list)
KINDS = (bool, int, float, str, list)


@dataclass(frozen=True)
class Option:
    """A declared ``key=value`` option: default, kind, range; ``nullable`` admits ``key=null``."""

    default: Any
    kind: type
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: tuple[Any, ...] | None = None
    nullable: bool = False
    help: str = ""
    bounds: Bounds = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise TypeError(f"Option kind must be one of {KINDS}, got {self.kind!r}")
        choices = None if self.choices is None else tuple(self.choices)
        object.__setattr__(self, "bounds", Bounds(self.ge, self.gt, self.le, self.lt, choices))

    def convert(self, key: str, value: Any, text: str) -> Any:
        """``value`` (as Hydra parsed it; ``text`` as typed) as this option's kind, range-checked."""
        if value is None:
            if self.nullable or self.default is None:
                return None
            raise InputError(f"{key} must be {_kind_name(self.kind)}, got null")
        converted = _as_kind(self.kind, value, text)
        if converted is _BAD:
            raise InputError(f"{key} must be {_kind_name(self.kind)}, got {text!r}")
        self.bounds.check(key, converted)
        return converted


_BAD = object()


def _kind_name(kind: type) -> str:
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string",
            list: "a list [a,b,...]"}[kind]


def _as_kind(kind: type, value: Any, text: str) -> Any:
    if kind is bool:
        return value if isinstance(value, bool) else _BAD
    if kind is int:
        if isinstance(value, bool):
            return _BAD
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            return int(value)  # n=1e5
        return value if isinstance(value, int) else _BAD
    if kind is float:
        return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else _BAD
    if kind is str:
        return value if isinstance(value, str) else text  # robot=123 is the name "123"
    return list(value) if isinstance(value, list) else [value]


@dataclass(frozen=True)
class Arguments:
    """Parsed arguments: the positional tokens and every declared option (defaults filled in)."""

    positional: list[str]
    options: dict[str, Any]
    given: frozenset[str]  # the option keys the user gave


def override_key(token: str) -> str:
    """The key of one ``key=value`` override (``+key``, ``++key`` and ``~key`` prefixes dropped)."""
    return token.partition("=")[0].lstrip("~+")


def parse_overrides(tokens: Sequence[str], command: str) -> list[Any]:
    """Hydra ``Override`` objects for ``tokens``; a syntax error is one line naming the command and token."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    parser = OverridesParser.create()
    parsed = []
    for token in tokens:
        try:
            parsed.extend(parser.parse_overrides([token]))
        except HydraException as exc:
            detail = [line for line in str(exc).splitlines() if line and not line.startswith(("See ", "Error parsing"))]
            raise InputError(f"{command}: cannot parse {token!r}" + (f" ({detail[0].strip()})" if detail else "")) \
                from None
    return parsed


def split_positional(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Tokens without ``=`` (paths, sub-command names) and ``key=value`` tokens, in order."""
    positional = [token for token in argv if "=" not in token]
    pairs = [token for token in argv if "=" in token]
    return positional, pairs


def parse_arguments(argv: Sequence[str], options: Mapping[str, Option], command: str, *,
                    positional: int | Iterable[int] = 0, usage: str | None = None) -> Arguments:
    """Parse and check ``argv`` against the declared ``options``.

    Parameters
    ----------
    argv
        The command's arguments: ``positional`` plain tokens and ``key=value`` options.
    options
        The declared options by key.
    command
        The command's name, prefixed to every error (``datagen dynamics: n must be > 0, got 0``).
    positional
        How many plain tokens the command takes (an int, or the admissible counts).
    usage
        Printed instead of the generic message when the count of plain tokens is wrong.
    """
    plain, pairs = split_positional(argv)
    counts = {positional} if isinstance(positional, int) else set(positional)
    if len(plain) not in counts:
        if usage:
            raise InputError(usage)
        raise InputError(f"{command}: unexpected argument {plain[0]!r}; options are key=value: {sorted(options)}"
                         if plain else f"{command}: missing argument")
    values = {key: declared.default for key, declared in options.items()}
    given: set[str] = set()
    for override in parse_overrides(pairs, command):
        key = override.key_or_group
        if key not in options or override.is_delete() or override.is_add():
            raise InputError(f"{command}: unknown option {override.input_line.partition('=')[0]!r}; "
                             f"options: {sorted(options)}")
        if key in given:
            raise InputError(f"{command}: {key} given twice")
        if override.is_sweep_override():
            raise InputError(f"{command}: {override.input_line!r} is a sweep; give one value")
        given.add(key)
        text = override.input_line.partition("=")[2]
        values[key] = options[key].convert(f"{command}: {key}", override.value(), text)
    return Arguments(plain, values, frozenset(given))


__all__ = ["Option", "Arguments", "parse_arguments", "parse_overrides", "split_positional", "override_key"]
