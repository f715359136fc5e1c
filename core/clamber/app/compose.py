"""Composing a planner from a resolved config: strategies are built once, here."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from clamber.errors import InputError
from clamber.interfaces import Planner, PlanningContext
from clamber.formats.environment import load_environment
from clamber.registry import LIST_GROUPS, Registry
from clamber.model.robot import RobotModel, robot_from_mapping
from clamber.model.types import Environment


def load_env(spec: str, seed: int = 0) -> Environment:
    """A builtin scene by name, or an environment file by path."""
    from clamber.scenes import SCENES, load_scene

    if spec in SCENES:
        return load_scene(spec, seed)
    path = Path(spec)
    if path.suffix.lower() in (".yaml", ".yml", ".json") or path.exists():
        return load_environment(path)
    raise InputError(f"env={spec!r} is neither a builtin scene nor a file; builtin: {sorted(SCENES)}")


def robot_of(cfg: DictConfig) -> RobotModel:
    """The robot of ``cfg.robot``. Its URDF is looked up only by the strategies that load the
    whole body (:meth:`RobotModel.urdf_path`): a quasi-static plan needs no robot-data package."""
    return robot_from_mapping(OmegaConf.to_container(cfg.robot, resolve=True), "robot")  # type: ignore[arg-type]


def build_planner(cfg: DictConfig, registry: Registry, environment: Environment,
                  robot: RobotModel) -> Planner:
    """Instantiate the planner of ``cfg.planner`` with the components it declares."""
    context = PlanningContext(environment, robot, int(cfg.seed))
    planner_cls = registry.get("planner", str(cfg.planner.name)).cls
    components: dict[str, Any] = {}
    for group in getattr(planner_cls, "components", ()):
        node = cfg.get(group)
        if node is None:
            raise InputError(f"config group {group!r} is required by planner {cfg.planner.name!r}")
        if group in LIST_GROUPS:
            components[group] = [registry.build(group, sub, context) for sub in node.values()]
        else:
            components[group] = registry.build(group, node, context)
    config = registry.make_config("planner", cfg.planner)
    return planner_cls(config, context, **components)  # type: ignore[call-arg]
