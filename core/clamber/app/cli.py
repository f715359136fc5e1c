"""The ``clamber`` command (SPEC §3): plan, validate, plugins, envs, bench.

Exit status: 0 a plan was found (or the command succeeded), 1 none was found
(the plan file is still written), 2 bad input or configuration — a one-line
``clamber: error: …`` naming the file, key or value, never a traceback — and 3
an internal error (a bug in clamber or a plugin: its traceback, then one
``clamber: internal error: …`` line), never reported as bad input.
"""
from __future__ import annotations

import json
import math
import re
import signal
import sys
import threading
import time
import traceback
from typing import Any, Callable, Sequence

from clamber.errors import InputError

USAGE = """usage: clamber <command> [options]

commands:
  plan [key=value ...]          plan on a scene (Hydra overrides: env=, out=, plot=, time_limit=, seed=,
                                search=, heuristic=, edge_cost=, feasibility=[..], transition=, robot=);
                                --cfg job prints the config, -m runs a sweep
  validate PLAN [env=PATH]      re-check a plan file independently of the planner
  plugins                       list installed plugins and the strategies they provide
  envs                          list the builtin scenes
  bench [key=value ...]         benchmark over scenes and seeds (see docs/benchmarks.md)
  surfaces INPUT out=env.yaml   an environment from a mesh, point cloud or height map (docs/surfaces.md)
  datagen KIND [key=value ...]  make a plugin's training data: sharded, resumable; backend=joblib|ray|slurm
  train KIND [data=DIR ...]     train a plugin's model on a data folder (see docs/data.md)
  evaluate KIND [args ...]      a plugin's evaluation: a model on fresh data, a plan by simulation
"""


def _fail(message: str) -> int:
    print(f"clamber: error: {' '.join(message.split())}", file=sys.stderr)
    return 2


def _block_list(overrides: Sequence[str]) -> list[str]:
    for item in overrides:
        match = re.fullmatch(r"\+?plugins\.block=\[?([^\]]*)\]?", item)
        if match:
            return [name.strip() for name in match.group(1).split(",") if name.strip()]
    return []


def prepare_registry(overrides: Sequence[str]):  # type: ignore[no-untyped-def]
    """Build the registry (honouring ``plugins.block``) and store every Config in the ConfigStore."""
    from clamber.registry import build_registry

    registry = build_registry(block=_block_list(overrides))
    registry.store_configs()
    return registry


def searchpath_override(registry) -> list[str]:  # type: ignore[no-untyped-def]
    """``hydra.searchpath=[...]`` for the YAML presets that plugins ship (``clamber_config_searchpath``)."""
    paths = registry.searchpath()
    return [f"hydra.searchpath=[{','.join(paths)}]"] if paths else []


def _hydra_error(exc: Exception, registry) -> InputError:  # type: ignore[no-untyped-def]
    text = str(exc)
    missing = re.search(r"Could not (?:find|load) '([\w]+)/([^']+)'", text)  # load: a list group's option
    if missing and missing.group(1) in registry.strategies:
        try:
            registry.get(missing.group(1), missing.group(2))
        except InputError as error:
            return error
    if "Could not find" in text and "robot" in text:
        from clamber.model.robot import CONF_DIR

        available = sorted(p.stem for p in (CONF_DIR / "robot").glob("*.yaml"))
        return InputError(f"{text.splitlines()[0]}; available robots: {available}")
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return InputError("; ".join(lines[:3]) or type(exc).__name__)


#: what Hydra and OmegaConf raise for a bad override, config group option or value (bad input, exit 2)
def _composition_errors() -> tuple[type[Exception], ...]:
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    return (HydraException, OmegaConfBaseException)


def compose(overrides: Sequence[str], config_name: str = "config", registry=None):  # type: ignore[no-untyped-def]
    """Compose and check the config (:func:`clamber.app.compose.check_config`), without planning.

    Errors of the overrides and values become one-line :class:`InputError`;
    ``registry`` (built from ``overrides`` when not given) is returned with the config.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from clamber.app.compose import check_config
    from clamber.model.robot import CONF_DIR

    if registry is None:
        registry = prepare_registry(overrides)
    else:
        registry.store_configs()  # the ConfigStore is process-wide: another registry may have filled it
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = hydra_compose(config_name=config_name, overrides=[*overrides, *searchpath_override(registry)])
    except _composition_errors() as exc:
        raise _hydra_error(exc, registry) from None
    check_config(cfg, registry)
    return cfg, registry


def _install_interrupt(stop: threading.Event) -> Callable[[], None]:
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum, frame):  # type: ignore[no-untyped-def]
        stop.set()

    signal.signal(signal.SIGINT, handler)
    return lambda: signal.signal(signal.SIGINT, previous)


def _progress(info: dict[str, Any]) -> None:
    best = info["best_cost"]
    best_text = f"{best:.2f}" if math.isfinite(best) else "-"
    print(f"clamber: {info['elapsed_s']:6.1f} s  {info['expansions']:7d} expansions  "
          f"{info['generated']:8d} generated  solutions {info['solutions']}  best {best_text}",
          file=sys.stderr, flush=True)


def run_plan(cfg, registry, quiet: bool = False) -> tuple[int, dict[str, Any]]:  # type: ignore[no-untyped-def]
    """Plan with a composed config; write the plan and picture; return (exit status, document).

    ``quiet`` leaves out the one-line summary on stderr (a validation report is still printed).
    """
    from clamber.app.compose import build_planner, check_config, finish_plan, load_env, robot_of
    from clamber.formats.plan import check_writable, write_json_atomic
    from clamber.interfaces import SearchLimits

    started = time.monotonic()
    options = check_config(cfg, registry)
    out = check_writable(options.out, "out")
    picture = check_writable(options.plot, "plot") if options.plot else None
    environment = load_env(options.env, options.seed)
    robot = robot_of(cfg)
    limits = SearchLimits(time_limit=options.time_limit, started=started, max_expansions=options.max_expansions,
                          on_progress=_progress if options.progress else None)
    restore = _install_interrupt(limits.stop)  # a Ctrl-C during setup stops the search before it starts
    try:
        planner = build_planner(cfg, registry, environment, robot)
        outcome = planner.plan(limits)
    finally:
        restore()
    document, report = finish_plan(outcome, cfg, registry, environment, robot)
    write_json_atomic(document, out)
    if picture is not None:
        from clamber.app.plot import plot_plan

        plot_plan(document, environment, picture)
    steps = len(document["transitions"])
    cost = document["solutions"][-1]["cost"] if document["solutions"] else None
    if not quiet:
        print(f"clamber: {document['status']}: {steps} transitions, cost {cost}, "
              f"{outcome.stats.get('planning_time_s', 0.0):.2f} s, validation "
              f"{'passed' if report.ok else 'FAILED'} -> {out}" + (f", {picture}" if picture else ""),
              file=sys.stderr)
    if not report.ok:
        print(report.summary(), file=sys.stderr)
    return (0 if outcome.status == "success" and report.ok else 1), document


def cmd_plan(argv: Sequence[str]) -> int:
    if "--cfg" in argv:
        from omegaconf import OmegaConf

        rest = [a for a in argv if a not in ("--cfg", "job", "all", "hydra", "-m", "--multirun")]
        cfg, _ = compose(rest)
        print(OmegaConf.to_yaml(cfg))
        return 0
    if "-m" in argv or "--multirun" in argv:
        from clamber.app.sweep import multirun

        return multirun(argv, lambda cfg, registry: run_plan(cfg, registry)[0])
    cfg, registry = compose(argv)
    return run_plan(cfg, registry)[0]


def cmd_validate(argv: Sequence[str]) -> int:
    from clamber.app.compose import load_env
    from clamber.validate import load_plan_document, validate_plan

    from clamber.app.arguments import Option, parse_arguments

    args = parse_arguments(argv, {"env": Option(None, str),
                                  "contacts": Option("index", str, choices=("index", "geometry"))},
                           "validate", positional=1,
                           usage="usage: clamber validate PLAN.json [env=PATH] [contacts=index|geometry]")
    paths, env = args.positional, args.options["env"]
    document = load_plan_document(paths[0])
    environment = load_env(env) if env is not None else None
    report = validate_plan(document, environment, source=paths[0], contacts=args.options["contacts"])
    if report.ok:
        print(f"{paths[0]}: valid ({len(document['stances'])} stances, {sum(report.checked.values())} checks)")
        return 0
    print(f"{paths[0]}: INVALID")
    print(report.summary())
    return 1


def cmd_plugins(argv: Sequence[str]) -> int:
    from clamber.data.commands import dataset_kinds

    registry = prepare_registry(argv)
    by_plugin: dict[str, dict[str, list[str]]] = {}
    for group, provided in registry.strategies.items():
        for name, entry in provided.items():
            by_plugin.setdefault(entry.plugin, {}).setdefault(group, []).append(name)
    for kind, (_, plugin) in dataset_kinds(registry).items():  # `clamber datagen KIND` / `clamber train KIND`
        by_plugin.setdefault(plugin, {}).setdefault("datagen", []).append(kind)
    for plugin in sorted(by_plugin):
        version = registry.versions.get(plugin, "")
        print(f"{plugin} {version}".rstrip())
        for group, names in sorted(by_plugin[plugin].items()):
            print(f"  {group}: {', '.join(sorted(names))}")
            for name in sorted(names) if group in registry.strategies else ():  # typed state extensions
                for extension in registry.strategies[group][name].cls.extensions:
                    print(f"    {name} attaches {extension.describe()}")
    for plugin, cause in sorted(registry.broken.items()):
        print(f"{plugin} (failed to load: {cause})")
    return 0


def cmd_envs(argv: Sequence[str]) -> int:
    from clamber.scenes import list_scenes

    if "--json" in argv:
        print(json.dumps([{"name": s.name, "chapter": s.chapter, "description": s.description}
                          for s in list_scenes()], indent=1))
        return 0
    for scene in list_scenes():
        print(f"{scene.name:22s} {scene.chapter:18s} {scene.description}")
    return 0


def cmd_bench(argv: Sequence[str]) -> int:
    from clamber.app.bench import run_bench

    return run_bench(argv)


def cmd_datagen(argv: Sequence[str]) -> int:
    from clamber.data.commands import datagen_command

    return datagen_command(argv)


def cmd_train(argv: Sequence[str]) -> int:
    from clamber.data.commands import train_command

    return train_command(argv)


def cmd_evaluate(argv: Sequence[str]) -> int:
    from clamber.app.evaluate import evaluate_command

    return evaluate_command(argv)


def cmd_surfaces(argv: Sequence[str]) -> int:
    from clamber.surfaces.command import cmd_surfaces as surfaces

    return surfaces(argv)


COMMANDS: dict[str, Callable[[Sequence[str]], int]] = {
    "plan": cmd_plan, "validate": cmd_validate, "plugins": cmd_plugins, "envs": cmd_envs, "bench": cmd_bench,
    "datagen": cmd_datagen, "train": cmd_train, "surfaces": cmd_surfaces, "evaluate": cmd_evaluate,
}


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(USAGE + plugin_usage())
        return 0 if args else 2
    try:
        command = COMMANDS.get(args[0])
        if command is None:
            extra = plugin_commands()
            command = extra.get(args[0])
            if command is None:
                return _fail(f"unknown command {args[0]!r}; available: {', '.join([*COMMANDS, *extra])}")
        return command(args[1:])
    except InputError as exc:
        return _fail(str(exc))
    except Exception as exc:  # not bad input: a bug in clamber or a plugin, reported as one (exit 3)
        traceback.print_exc()
        print(f"clamber: internal error (a bug, not bad input; please report it): {type(exc).__name__}: "
              f"{' '.join(str(exc).split())}", file=sys.stderr)
        return 3


def plugin_commands(with_plugin: bool = False) -> dict[str, Any]:
    """Sub-commands that plugins add through the ``clamber_commands`` hook.

    ``{name: main}``, or ``{name: (plugin, main)}`` with ``with_plugin``. A plugin
    that fails to load is reported (stderr) and its commands are absent.
    """
    from clamber.registry import build_registry

    manager = build_registry().manager
    commands: dict[str, Any] = {}
    for impl in manager.hook.clamber_commands.get_hookimpls():
        plugin = manager.get_name(impl.plugin)
        for name, function in (impl.function() or {}).items():
            if name in COMMANDS or name in commands:
                raise InputError(f"plugin command {name!r} is defined twice")
            commands[name] = (plugin, function) if with_plugin else function
    return commands


def plugin_usage() -> str:
    """The help lines of the plugins' sub-commands (the first line of each one's docstring)."""
    lines = []
    for name, (plugin, function) in sorted(plugin_commands(with_plugin=True).items()):
        doc = (function.__doc__ or "").strip().splitlines()
        summary = doc[0].replace("``", "").split(":")[0] if doc else f"clamber {name}"
        lines.append(f"  {summary.removeprefix('clamber '):28s}  ({plugin})")
    return "\nplugin commands:\n" + "\n".join(lines) + "\n" if lines else ""


if __name__ == "__main__":
    sys.exit(main())
