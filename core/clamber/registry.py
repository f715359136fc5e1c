"""The plugin registry: builds the pluggy manager and resolves strategy names.

Every plugin comes from the ``clamber.plugins`` entry-point group, the core's
own strategies too (``clamber.builtin``, declared by the ``clamber``
distribution; pytest's model): the core names no plugin. With
``CLAMBER_DISABLE_PLUGIN_AUTOLOAD=1`` only the core distribution's own entry
points load. Every strategy's ``Config`` dataclass is stored in Hydra's
ConfigStore under its group, so ``heuristic=dijkstra_grid
heuristic.resolution=0.1`` works with no YAML; the top-level options that
plugins declare (``clamber_config_options``) are stored as the
``plugin_options`` node of the primary config's defaults list.
"""
from __future__ import annotations

import dataclasses
import importlib
import os
import sys
import typing
from dataclasses import dataclass, fields, is_dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any, Iterable, Mapping

import pluggy

from clamber import hookspecs
from clamber.errors import InputError
from clamber.interfaces import (
    CapturabilityModel,
    EdgeCost,
    FeasibilityChecker,
    Heuristic,
    MotionGenerator,
    PlanLibrary,
    Planner,
    PlanningContext,
    SearchAlgorithm,
    Segmenter,
    Strategy,
    TransitionModel,
    TraversabilityModel,
)

ENTRY_POINT_GROUP = "clamber.plugins"
AUTOLOAD_ENV = "CLAMBER_DISABLE_PLUGIN_AUTOLOAD"
#: the distribution whose entry points load even when autoload is disabled (the core itself)
CORE_DISTRIBUTION = "clamber"
#: the core's own strategies, registered directly only when the core runs without its metadata
#: (a bare source tree on ``PYTHONPATH``); installed, they come from the core's entry point
CORE_PLUGIN = "clamber.builtin"
#: the ConfigStore node (in the primary config's defaults list) holding the plugins' top-level options
OPTIONS_NODE = "plugin_options"

#: config group -> (hook name, interface)
GROUPS: dict[str, tuple[str, type[Strategy]]] = {
    "search": ("clamber_search_algorithms", SearchAlgorithm),
    "heuristic": ("clamber_heuristics", Heuristic),
    "edge_cost": ("clamber_edge_costs", EdgeCost),
    "feasibility": ("clamber_feasibility_checkers", FeasibilityChecker),
    "transition": ("clamber_transition_models", TransitionModel),
    "planner": ("clamber_planners", Planner),
    "motion_generator": ("clamber_motion_generators", MotionGenerator),
    "plan_library": ("clamber_plan_libraries", PlanLibrary),
    "capturability": ("clamber_capturability_models", CapturabilityModel),
    "traversability": ("clamber_traversability_models", TraversabilityModel),
    "segmenter": ("clamber_segmenters", Segmenter),
}
#: groups where several options are selected at once (``feasibility=[a,b]``, ``edge_cost=[a,b]``)
LIST_GROUPS = frozenset({"feasibility", "edge_cost"})


@dataclass(frozen=True)
class Provided:
    """A registered strategy: its class and the plugin (and version) that provides it."""

    name: str
    group: str
    cls: type[Strategy]
    plugin: str
    version: str


class Registry:
    """Strategies by group and name, from every registered plugin."""

    def __init__(self, manager: pluggy.PluginManager, broken: Mapping[str, str] | None = None,
                 versions: Mapping[str, str] | None = None) -> None:
        self.manager = manager
        self.broken = dict(broken or {})
        self.versions = dict(versions or {})
        self.strategies: dict[str, dict[str, Provided]] = {g: {} for g in GROUPS}
        offered: list[tuple[str, type, str, Any, str]] = []
        for group, (hook_name, interface) in GROUPS.items():
            for impl in getattr(manager.hook, hook_name).get_hookimpls():
                plugin_name = manager.get_name(impl.plugin) or repr(impl.plugin)
                provided = self._call(impl, plugin_name)
                offered.extend((group, interface, name, cls, plugin_name) for name, cls in (provided or {}).items())
        self.options: dict[str, tuple[str, dataclasses.Field[Any], Any]] = {}
        self._option_classes: dict[str, type] = {}
        for impl in manager.hook.clamber_config_options.get_hookimpls():
            plugin_name = manager.get_name(impl.plugin) or repr(impl.plugin)
            self._add_options(self._call(impl, plugin_name), plugin_name)
        for group, interface, name, cls, plugin_name in offered:
            if plugin_name not in self.broken:
                self._add(group, interface, name, cls, plugin_name)
        self.options = {k: v for k, v in self.options.items() if v[0] not in self.broken}

    def _call(self, impl: Any, plugin: str) -> Any:
        """Call one plugin's registration hook; a plugin whose hook cannot import (a missing
        dependency) is reported and unregistered like one that fails to load."""
        if plugin in self.broken:
            return None
        try:
            return impl.function()
        except Exception as exc:  # a plugin's own failure: report it, keep the other plugins
            if plugin == CORE_PLUGIN:
                raise  # the core's own strategies failing is an internal error
            self._report_broken(plugin, exc)
            self.manager.unregister(name=plugin)
            return None

    def _report_broken(self, plugin: str, exc: BaseException) -> None:
        self.broken[plugin] = f"{type(exc).__name__}: {exc}"
        print(f"clamber: warning: plugin {plugin!r} failed to load ({self.broken[plugin]})", file=sys.stderr)

    def _add_options(self, options: Any, plugin: str) -> None:
        """Record the top-level options of one plugin's ``clamber_config_options`` dataclass."""
        if options is None:
            return
        if not is_dataclass(options) or not isinstance(options, type):
            raise InputError(f"plugin {plugin!r}: clamber_config_options must return a dataclass, got {options!r}")
        hints = typing.get_type_hints(options)
        reserved = set(GROUPS) | set(_primary_keys())
        for option in fields(options):
            if option.name in reserved:
                raise InputError(f"plugin {plugin!r}: option {option.name!r} is a key of clamber's own config")
            if option.name in self.options:
                raise InputError(f"duplicate option {option.name!r}: declared by plugin "
                                 f"{self.options[option.name][0]!r} and by plugin {plugin!r}")
            self.options[option.name] = (plugin, option, hints[option.name])
            self._option_classes[option.name] = options

    def _add(self, group: str, interface: type, name: str, cls: type, plugin: str) -> None:
        if not (isinstance(cls, type) and issubclass(cls, interface)):
            raise InputError(f"plugin {plugin!r}: {group} {name!r} is not a {interface.__name__} subclass")
        config = getattr(cls, "Config", None)
        if not (is_dataclass(config) and any(f.name == "name" for f in fields(config))):
            raise InputError(f"plugin {plugin!r}: {group} {name!r} lacks a Config dataclass with a 'name'")
        if config.name != name:  # type: ignore[union-attr]
            raise InputError(f"plugin {plugin!r}: {group} {name!r} has Config.name {config.name!r}")  # type: ignore[union-attr]
        existing = self.strategies[group].get(name)
        if existing is not None:
            raise InputError(f"duplicate {group} strategy {name!r}: provided by plugin {existing.plugin!r} "
                             f"and by plugin {plugin!r}")
        self.strategies[group][name] = Provided(name, group, cls, plugin, self.versions.get(plugin, ''))

    def names(self, group: str) -> list[str]:
        return sorted(self.strategies[group])

    def get(self, group: str, name: str) -> Provided:
        """The strategy ``name`` of ``group``; an unknown name lists what is available."""
        if group not in self.strategies:
            raise InputError(f"unknown config group {group!r}; available: {sorted(self.strategies)}")
        try:
            return self.strategies[group][name]
        except KeyError:
            available = ", ".join(f"{n} ({p.plugin})" for n, p in sorted(self.strategies[group].items()))
            raise InputError(f"unknown {group} {name!r}; available: {available}") from None

    def build(self, group: str, node: Any, context: PlanningContext) -> Strategy:
        """Instantiate a strategy from its config node (a mapping with ``name``)."""
        config = self.make_config(group, node)
        return self.get(group, config.name).cls(config, context)

    def make_config(self, group: str, node: Any) -> Any:
        """The strategy's ``Config`` dataclass from a mapping/DictConfig, checking every key."""
        from omegaconf import DictConfig, OmegaConf
        from omegaconf.errors import MissingMandatoryValue, ValidationError

        from clamber.interfaces.options import check_booleans, check_fields

        mapping = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)
        name = mapping.get("name")
        if not isinstance(name, str):
            raise InputError(f"{group}: missing 'name'")
        config_cls = self.get(group, name).cls.Config
        key = f"{group}.{name}" if group in LIST_GROUPS else group
        allowed = {f.name for f in fields(config_cls)}
        unknown = sorted(set(mapping) - allowed)
        if unknown:
            raise InputError(f"{key}.{unknown[0]}: unknown option of {group} {name!r}; "
                             f"options: {sorted(allowed - {'name'})}")
        check_booleans(config_cls, mapping, key)
        schema = OmegaConf.structured(config_cls)  # a Config OmegaConf cannot read is the plugin's bug: not caught
        try:  # only a value of the wrong type (or a missing one) is bad input
            config = OmegaConf.to_object(OmegaConf.merge(schema, mapping))
        except (ValidationError, MissingMandatoryValue) as exc:
            field = getattr(exc, "full_key", None) or getattr(exc, "key", None)
            raise InputError(f"{key}.{field}: {str(exc).splitlines()[0]}" if field else
                             f"{key}: {str(exc).splitlines()[0]}") from None
        check_fields(config, key)  # the ranges the Config declares with clamber.interfaces.options.option
        return config

    def store_configs(self) -> None:
        """Store every strategy's Config in Hydra's ConfigStore under its group."""
        from hydra.core.config_store import ConfigStore

        store = ConfigStore.instance()
        for group in self.strategies:  # the store is process-wide: forget strategies of earlier registries
            store.repo.pop(group, None)
        for group, provided in self.strategies.items():
            for name, entry in provided.items():
                package = f"{group}.{name}" if group in LIST_GROUPS else group
                store.store(group=group, name=name, node=entry.cls.Config, package=package,
                            provider=entry.plugin)
        store.store(name=OPTIONS_NODE, node=self.options_node(), provider="clamber")

    def check_options(self, cfg: Any) -> None:
        """Build each plugin's options dataclass from the composed config, so that its
        ``__post_init__`` refuses a bad value (an :class:`InputError`) before planning."""
        from omegaconf import DictConfig, OmegaConf

        by_class: dict[type, dict[str, Any]] = {}
        for name, (_, option, _) in self.options.items():
            if name in cfg:
                value = cfg[name]
                value = OmegaConf.to_container(value, resolve=True) if isinstance(value, DictConfig) else value
                by_class.setdefault(self._option_classes[name], {})[name] = value
        for cls, values in by_class.items():
            cls(**values)

    def options_node(self) -> Any:
        """Every plugin's top-level options, each a typed node with its default.

        The node itself is a plain mapping (not a structured config), so that
        merging it at the root of the config does not make it the schema of
        the whole config; its values keep their types (``motion=abc`` fails).
        """
        from omegaconf import OmegaConf

        spec = []
        for name, (_, option, hint) in sorted(self.options.items()):
            default = (dataclasses.field(default_factory=option.default_factory)
                       if option.default_factory is not dataclasses.MISSING else dataclasses.field(default=option.default))
            spec.append((name, hint, default))
        typed = OmegaConf.structured(dataclasses.make_dataclass("PluginOptions", spec))
        node = OmegaConf.create({})
        for name in typed:
            node[name] = typed._get_node(name)
        return node

    def searchpath(self) -> list[str]:
        return [p for paths in self.manager.hook.clamber_config_searchpath() for p in (paths or [])]


def _primary_keys() -> list[str]:
    """The top-level keys of clamber's primary config (``conf/config.yaml``)."""
    import yaml

    from clamber.model.robot import CONF_DIR

    with open(CONF_DIR / "config.yaml") as handle:
        return [key for key in yaml.safe_load(handle) if key != "defaults"]


def _from_core(ep: EntryPoint) -> bool:
    dist = ep.dist
    return dist is not None and dist.metadata["Name"].lower().replace("_", "-") == CORE_DISTRIBUTION


def build_registry(block: Iterable[str] = (), autoload: bool | None = None) -> Registry:
    """Register the plugins of the ``clamber.plugins`` entry points (unless blocked).

    With autoload disabled (argument, or ``CLAMBER_DISABLE_PLUGIN_AUTOLOAD=1``)
    only the core distribution's own entry points load. A plugin that fails to
    import, or whose registration hook fails (a missing dependency), is
    reported on stderr with its name and cause and skipped; the others still
    load.
    """
    blocked = set(block)
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    if autoload is None:
        autoload = os.environ.get(AUTOLOAD_ENV, "") in ("", "0")
    versions: dict[str, str] = {}
    broken: dict[str, str] = {}
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        if ep.name in blocked or ep.value in blocked or manager.has_plugin(ep.name):
            continue
        if not (autoload or _from_core(ep)):
            continue
        try:
            plugin = ep.load()
        except Exception as exc:  # report, keep going: one broken plugin must not break the rest
            if _from_core(ep):
                raise  # the core's own strategies failing to import is an internal error
            broken[ep.name] = f"{type(exc).__name__}: {exc}"
            print(f"clamber: warning: plugin {ep.name!r} failed to load ({broken[ep.name]})", file=sys.stderr)
            continue
        manager.register(plugin, name=ep.name)
        versions[ep.name] = ep.dist.version if ep.dist is not None else ""
    if not manager.has_plugin(CORE_PLUGIN) and CORE_PLUGIN not in blocked:
        from clamber import __version__

        manager.register(importlib.import_module(CORE_PLUGIN), name=CORE_PLUGIN)
        versions[CORE_PLUGIN] = __version__
    return Registry(manager, broken, versions)
