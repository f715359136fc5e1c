"""The plugin registry: builds the pluggy manager and resolves strategy names.

Built-in plugins are registered through the same hooks as third-party ones
(pytest's model); third-party plugins come from the ``clamber.plugins``
entry-point group unless ``CLAMBER_DISABLE_PLUGIN_AUTOLOAD=1``. Every strategy's
``Config`` dataclass is stored in Hydra's ConfigStore under its group, so
``heuristic=dijkstra_grid heuristic.resolution=0.1`` works with no YAML.
"""
from __future__ import annotations

import importlib
import os
import sys
from dataclasses import dataclass, fields, is_dataclass
from importlib.metadata import entry_points
from typing import Any, Iterable, Mapping

import pluggy

from clamber import hookspecs
from clamber.errors import InputError
from clamber.interfaces import (
    EdgeCost,
    FeasibilityChecker,
    Heuristic,
    Planner,
    PlanningContext,
    SearchAlgorithm,
    Strategy,
    TransitionModel,
)

ENTRY_POINT_GROUP = "clamber.plugins"
AUTOLOAD_ENV = "CLAMBER_DISABLE_PLUGIN_AUTOLOAD"
BUILTIN_PLUGINS = ("clamber.builtin", "clamber_kinematics", "clamber_dynamics")

#: config group -> (hook name, interface)
GROUPS: dict[str, tuple[str, type[Strategy]]] = {
    "search": ("clamber_search_algorithms", SearchAlgorithm),
    "heuristic": ("clamber_heuristics", Heuristic),
    "edge_cost": ("clamber_edge_costs", EdgeCost),
    "feasibility": ("clamber_feasibility_checkers", FeasibilityChecker),
    "transition": ("clamber_transition_models", TransitionModel),
    "planner": ("clamber_planners", Planner),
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
        for group, (hook_name, interface) in GROUPS.items():
            hook = getattr(manager.hook, hook_name)
            for impl in hook.get_hookimpls():
                plugin_name = manager.get_name(impl.plugin) or repr(impl.plugin)
                provided = impl.function() or {}
                for name, cls in provided.items():
                    self._add(group, interface, name, cls, plugin_name)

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

        mapping = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)
        name = mapping.get("name")
        if not isinstance(name, str):
            raise InputError(f"{group}: missing 'name'")
        config_cls = self.get(group, name).cls.Config
        allowed = {f.name for f in fields(config_cls)}
        unknown = sorted(set(mapping) - allowed)
        if unknown:
            raise InputError(f"{group}.{unknown[0]}: unknown option of {group} {name!r}; "
                             f"options: {sorted(allowed - {'name'})}")
        try:
            merged = OmegaConf.merge(OmegaConf.structured(config_cls), mapping)
            return OmegaConf.to_object(merged)
        except Exception as exc:  # omegaconf validation errors
            raise InputError(f"{group} {name!r}: {str(exc).splitlines()[0]}") from None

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

    def searchpath(self) -> list[str]:
        return [p for paths in self.manager.hook.clamber_config_searchpath() for p in (paths or [])]


def build_registry(block: Iterable[str] = (), autoload: bool | None = None) -> Registry:
    """Register the built-in plugins, then third-party entry points (unless disabled or blocked).

    A third-party plugin that fails to import is reported on stderr with its
    name and cause and skipped; the others still load.
    """
    blocked = set(block)
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    for module_name in BUILTIN_PLUGINS:
        if module_name not in blocked:
            manager.register(importlib.import_module(module_name), name=module_name)
    if autoload is None:
        autoload = os.environ.get(AUTOLOAD_ENV, "") in ("", "0")
    from clamber import __version__

    versions = {name: __version__ for name in BUILTIN_PLUGINS}
    broken: dict[str, str] = {}
    if autoload:
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            if ep.name in blocked or ep.value in blocked or manager.has_plugin(ep.name):
                continue
            try:
                plugin = ep.load()
            except Exception as exc:  # report, keep going: one broken plugin must not break the rest
                broken[ep.name] = f"{type(exc).__name__}: {exc}"
                print(f"clamber: warning: plugin {ep.name!r} failed to load ({broken[ep.name]})",
                      file=sys.stderr)
                continue
            manager.register(plugin, name=ep.name)
            versions[ep.name] = ep.dist.version if ep.dist is not None else ""
    return Registry(manager, broken, versions)
