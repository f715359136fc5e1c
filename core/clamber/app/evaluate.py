"""``clamber evaluate KIND ...``: the evaluations the plugins register (``clamber_evaluations``).

A learned model is judged on data it never saw (``clamber evaluate dynamics
data=DIR``), a plan by simulation (``clamber evaluate capturability
plan.json``); the core only dispatches to the kind's plugin.
"""
from __future__ import annotations

from typing import Callable, Sequence

from clamber.errors import InputError

Evaluation = Callable[[Sequence[str]], int]


def evaluation_kinds() -> dict[str, tuple[Evaluation, str]]:
    """Every registered evaluation: ``{kind: (main, the plugin that registered it)}``."""
    from clamber.registry import build_registry

    registry = build_registry()
    kinds: dict[str, tuple[Evaluation, str]] = {}
    for impl in registry.manager.hook.clamber_evaluations.get_hookimpls():
        plugin = registry.manager.get_name(impl.plugin) or repr(impl.plugin)
        for kind, function in (impl.function() or {}).items():
            if not callable(function):
                raise InputError(f"plugin {plugin!r}: evaluation {kind!r} is not callable")
            if kind in kinds:
                raise InputError(f"evaluation kind {kind!r} is registered by {kinds[kind][1]!r} and {plugin!r}")
            kinds[kind] = (function, plugin)
    return kinds


def evaluate_command(argv: Sequence[str]) -> int:
    """``clamber evaluate KIND [arguments]``: run the kind's evaluation; ``--help`` lists the kinds."""
    kinds = evaluation_kinds()
    available = ", ".join(sorted(kinds)) or "none (no installed plugin registers one)"
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: clamber evaluate KIND [arguments]")
        for kind, (function, plugin) in sorted(kinds.items()):
            usage = (function.__doc__ or "").strip().splitlines()
            print(f"  {kind:<16} ({plugin}) {usage[0] if usage else ''}")
        return 0 if argv else 2
    if argv[0] not in kinds:
        raise InputError(f"evaluate: unknown kind {argv[0]!r}; available: {available}")
    return kinds[argv[0]][0](list(argv[1:]))


__all__ = ["evaluate_command", "evaluation_kinds"]
