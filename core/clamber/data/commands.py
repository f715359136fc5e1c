"""``clamber datagen KIND [key=value ...]`` and ``clamber train KIND [key=value ...]``.

The kinds are whatever installed plugins register through the
``clamber_datasets`` hook (:class:`~clamber.data.spec.DatasetSpec`); the core
names none. ``clamber datagen KIND --help`` lists a kind's options.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Mapping, Sequence

from clamber.app.arguments import Option, parse_arguments
from clamber.data.dataset import open_dataset
from clamber.data.driver import datagen_options, generate
from clamber.data.spec import DatasetSpec
from clamber.errors import InputError

if TYPE_CHECKING:
    from clamber.registry import Registry


def dataset_kinds(registry: "Registry | None" = None) -> dict[str, tuple[DatasetSpec, str]]:
    """Every registered data kind: ``{kind: (spec, the distribution that registered it)}``."""
    from clamber.registry import build_registry

    registry = registry or build_registry()
    kinds: dict[str, tuple[DatasetSpec, str]] = {}
    for impl in registry.manager.hook.clamber_datasets.get_hookimpls():
        plugin = registry.manager.get_name(impl.plugin) or repr(impl.plugin)
        for kind, spec in (impl.function() or {}).items():
            if not isinstance(spec, DatasetSpec) or spec.kind != kind:
                raise InputError(f"plugin {plugin!r}: dataset {kind!r} is not a DatasetSpec of that kind")
            if kind in kinds:
                raise InputError(f"dataset kind {kind!r} is registered by {kinds[kind][1]!r} and {plugin!r}")
            kinds[kind] = (spec, plugin)
    return kinds


def _kind(command: str, argv: Sequence[str]) -> tuple[DatasetSpec, str]:
    kinds = dataset_kinds()
    available = ", ".join(sorted(kinds)) or "none (no installed plugin registers one)"
    if not argv or "=" in argv[0] or argv[0].startswith("-"):
        raise InputError(f"usage: clamber {command} KIND [key=value ...]; kinds: {available}")
    if argv[0] not in kinds:
        raise InputError(f"{command}: unknown kind {argv[0]!r}; available: {available}")
    return kinds[argv[0]]


def _help(command: str, spec: DatasetSpec, options: Mapping[str, Option]) -> int:
    print(f"clamber {command} {spec.kind}: {spec.description}")
    for key, option in options.items():
        default = "" if option.default is None else option.default
        print(f"  {f'{key}={default}':<26} {option.help}")
    return 0


def datagen_command(argv: Sequence[str]) -> int:
    """``clamber datagen KIND [key=value ...]`` (:func:`clamber.data.driver.generate`)."""
    spec, plugin = _kind("datagen", argv)
    options = datagen_options(spec)
    if "--help" in argv[1:] or "-h" in argv[1:]:
        return _help("datagen", spec, options)
    args = parse_arguments(argv[1:], options, command=f"datagen {spec.kind}")
    generate(spec, args.options, provider=plugin)
    return 0


def train_command(argv: Sequence[str]) -> int:
    """``clamber train KIND [data=FOLDER] [key=value ...]``: the kind's trainer on a finished data folder."""
    spec, _ = _kind("train", argv)
    if spec.train is None:
        raise InputError(f"train: kind {spec.kind!r} has no trainer")
    options = {"data": Option(f"data/{spec.kind}", str, help="the data folder (clamber datagen KIND out=)"),
               **spec.train_options}
    if "--help" in argv[1:] or "-h" in argv[1:]:
        return _help("train", spec, options)
    args = parse_arguments(argv[1:], options, command=f"train {spec.kind}")
    dataset = open_dataset(Path(str(args.options["data"])), spec)
    return spec.train(dataset, args.options)


__all__ = ["dataset_kinds", "datagen_command", "train_command"]
