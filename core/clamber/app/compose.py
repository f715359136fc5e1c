"""Composing a planner from a resolved config: strategies are built once, here.

:func:`check_config` checks a composed config without planning — the
top-level keys against :class:`RunOptions` and every strategy's ``Config``
(types and declared ranges, :mod:`clamber.interfaces.options`) — so a bad value
is a one-line error before any file is written or any sweep job launched.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Optional

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import InterpolationResolutionError, ValidationError

from clamber.errors import InputError
from clamber.interfaces import Planner, PlanningContext
from clamber.interfaces.options import check_booleans, check_fields, option
from clamber.formats.environment import load_environment
from clamber.model.robot import RobotModel, robot_from_mapping
from clamber.model.types import Environment
from clamber.registry import GROUPS, LIST_GROUPS, Registry


@dataclass
class RunOptions:
    """The top-level keys of ``conf/config.yaml`` that ``clamber plan`` reads, with their types and ranges."""

    env: str = "flat"
    seed: int = option(0, ge=0)                       # numpy's generators take no negative seed
    time_limit: float = option(30.0, gt=0)             # seconds
    max_expansions: Optional[int] = option(None, gt=0)
    out: str = "plan.json"
    plot: Optional[str] = "plan.png"
    progress: bool = True


_KINDS = (("int", "an integer"), ("float", "a number"), ("str", "a string"), ("bool", "true or false"))


def run_options(cfg: DictConfig) -> RunOptions:
    """The top-level keys of ``cfg`` as :class:`RunOptions`; a wrong type or range is an :class:`InputError`."""
    missing = [f.name for f in fields(RunOptions) if f.name not in cfg]
    if missing:
        raise InputError(f"{missing[0]}= is required (a top-level key of conf/config.yaml)")
    given = {f.name: cfg[f.name] for f in fields(RunOptions)}
    check_booleans(RunOptions, given, "")
    try:
        options = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(RunOptions), given))
    except ValidationError as exc:
        key = str(exc.key)
        kind = {f.name: str(f.type) for f in fields(RunOptions)}.get(key, "")
        wanted = next((text for word, text in _KINDS if word in kind), "another type")
        value = given.get(key)
        raise InputError(f"{key} must be {wanted}{' or null' if 'Optional' in kind else ''}, got "
                         f"{'null' if value is None else repr(value)}") from None
    check_fields(options, "")
    if not options.out:  # type: ignore[union-attr]
        raise InputError("out= must be a file path")
    return options  # type: ignore[return-value]


def check_config(cfg: DictConfig, registry: Registry) -> RunOptions:
    """Check a composed config without planning: interpolations, the top-level keys, the robot and every
    selected strategy's options."""
    try:
        OmegaConf.to_container(cfg, resolve=True)
    except InterpolationResolutionError as exc:
        raise InputError(f"{exc.full_key}: {str(exc).splitlines()[0]}") from None
    options = run_options(cfg)
    check_robot(cfg.robot)
    planner_cls = registry.get("planner", str(cfg.planner.name)).cls if cfg.get("planner") is not None else None
    for group in GROUPS:
        node = cfg.get(group)
        if node is None and planner_cls is not None and group in getattr(planner_cls, "components", ()):
            node = component_node(cfg, group, planner_cls)
        if node is None:
            continue
        if group in LIST_GROUPS:
            for sub in node.values():
                registry.make_config(group, sub)
        else:
            registry.make_config(group, node)
    registry.check_options(cfg)  # the plugins' top-level options (clamber_config_options)
    source = env_source(options.env)
    if isinstance(source, Path):
        load_environment(source)  # a file is read and checked here too (a sweep job's, before any job runs)
    return options


def env_source(spec: str) -> str | Path:
    """``spec`` as a builtin scene name or an existing environment file, else an :class:`InputError`."""
    from clamber.scenes import SCENES

    if spec in SCENES:
        return spec
    path = Path(spec)
    if path.suffix.lower() in (".yaml", ".yml", ".json") or path.exists():
        if not path.is_file():
            raise InputError("cannot read environment file (No such file or directory)", spec)
        return path
    raise InputError(f"env={spec!r} is neither a builtin scene nor a file; builtin: {sorted(SCENES)}")


def load_env(spec: str, seed: int = 0) -> Environment:
    """A builtin scene by name, or an environment file by path."""
    from clamber.scenes import load_scene

    source = env_source(spec)
    return load_scene(spec, seed) if isinstance(source, str) else load_environment(source)


def _number(key: str, value: Any, positive: bool) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{key} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise InputError(f"{key} must be > 0, got {value!r}")


def check_robot(node: Any) -> None:
    """The numbers of a robot description (``conf/robot/*.yaml``, ``robot.mass=...``): finite, and positive
    for masses, heights, sizes and reach bounds; keys are named ``robot.…``."""
    data = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    if not isinstance(data, dict):
        raise InputError(f"robot must be a robot description, got {data!r}")
    for key in ("mass", "torso_height", "com_height"):
        if key in data:
            _number(f"robot.{key}", data[key], positive=True)
    for key, value in (data.get("reach") or {}).items():
        for index, item in enumerate(value if isinstance(value, list) else [value]):
            _number(f"robot.reach.{key}" + (f"[{index}]" if isinstance(value, list) else ""), item, positive=True)
    for name, entry in (data.get("end_effectors") or {}).items():
        for key in ("size", "link_box", "frame_offset"):
            for index, item in enumerate((entry or {}).get(key) or []):
                _number(f"robot.end_effectors.{name}.{key}[{index}]", item, positive=key != "frame_offset")
    for hand, point in (data.get("shoulders") or {}).items():
        for index, item in enumerate(point or []):
            _number(f"robot.shoulders.{hand}[{index}]", item, positive=False)


def robot_of(cfg: DictConfig) -> RobotModel:
    """The robot of ``cfg.robot``. Its URDF is looked up only by the strategies that load the
    whole body (:meth:`RobotModel.urdf_path`): a quasi-static plan needs no robot-data package."""
    return robot_from_mapping(OmegaConf.to_container(cfg.robot, resolve=True), "robot")  # type: ignore[arg-type]


def component_node(cfg: DictConfig, group: str, planner_cls: type) -> Any:
    """The config node of a planner component: the config's, else ``{name: <the planner's default>}``."""
    node = cfg.get(group)
    if node is not None:
        return node
    default = getattr(planner_cls, "component_defaults", {}).get(group)
    if default is None:
        raise InputError(f"config group {group!r} is required by planner {cfg.planner.name!r}")
    return {"name": default}


def build_planner(cfg: DictConfig, registry: Registry, environment: Environment,
                  robot: RobotModel) -> Planner:
    """Instantiate the planner of ``cfg.planner`` with the components it declares."""
    context = PlanningContext(environment, robot, int(cfg.seed), strategies=registry)
    planner_cls = registry.get("planner", str(cfg.planner.name)).cls
    components: dict[str, Any] = {}
    for group in getattr(planner_cls, "components", ()):
        node = component_node(cfg, group, planner_cls)
        if group in LIST_GROUPS:
            components[group] = [registry.build(group, sub, context) for sub in node.values()]
        else:
            components[group] = registry.build(group, node, context)
    config = registry.make_config("planner", cfg.planner)
    return planner_cls(config, context, **components)  # type: ignore[call-arg]


def finish_plan(outcome: Any, cfg: DictConfig, registry: Registry, environment: Environment,
                robot: RobotModel) -> tuple[dict[str, Any], Any]:
    """The SPEC §2 document of a planner's outcome and its validation report.

    The document is built, completed by the plugins' ``clamber_plan_finished``
    hooks (a trajectory, statistics) and re-checked by the independent
    validator, whose verdict goes into ``stats.validation``; ``clamber plan``
    and the in-process planners of the data kinds share this one path.
    """
    from clamber.formats.plan import plan_document
    from clamber.validate import validate_plan

    config = OmegaConf.to_container(cfg, resolve=True)
    document = plan_document(outcome, environment, robot, config)  # type: ignore[arg-type]
    registry.manager.hook.clamber_plan_finished(document=document, environment=environment, robot=robot,
                                                config=config)
    report = validate_plan(document, environment, robot)
    document["stats"]["validation"] = "passed" if report.ok else report.summary().splitlines()
    return document, report
