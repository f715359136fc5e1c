"""``clamber motion`` and ``clamber view``, and the ``motion`` option of ``clamber plan``."""
from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

from clamber.errors import InputError
from clamber.model.robot import RobotModel
from clamber.model.types import Environment
from clamber_kinematics.model import load_body
from clamber_kinematics.motion import MotionResult, MotionSettings, trajectory_block
from clamber_kinematics.planfile import plan_sequence, read_plan

MOTION_USAGE = ("usage: clamber motion PLAN.json [out=PATH] [method=interpolation|ces] [dt=0.05] [shift_time=0.6] "
                "[swing_time=1.0] [apex=0.1] [iterations=20 ...]")
#: the registered motion generator ``clamber motion`` and ``clamber plan motion=true`` use unless told
DEFAULT_METHOD = "interpolation"
GROUP = "motion_generator"
POSITIVE = {"dt", "shift_time", "swing_time", "max_iterations"}
VIEW_USAGE = "usage: clamber view PLAN.json [out=PLAN.html] [meshes=collision|visual] [fps=20]"


def _arguments(argv: Sequence[str], usage: str, allowed: set[str]) -> tuple[str, dict[str, str]]:
    """The plan path and the options given (as typed; :func:`motion_settings` converts them)."""
    from clamber.app.arguments import Option, parse_arguments

    command = usage.split()[2]  # "usage: clamber motion ..." -> "motion"
    args = parse_arguments(argv, {key: Option("", str) for key in sorted(allowed)}, command, positional=1,
                           usage=usage)
    return args.positional[0], {key: args.options[key] for key in sorted(args.given)}


def motion_settings(options: Mapping[str, Any], source: str = "motion") -> MotionSettings:
    """:class:`MotionSettings` from ``key=value`` options or a config mapping; bad values are InputErrors."""
    fields = {f.name: f for f in dataclasses.fields(MotionSettings)}
    values: dict[str, Any] = {}
    for key, raw in options.items():
        if key not in fields:
            raise InputError(f"{source}.{key}: unknown option; options: {sorted(fields)}")
        kind = type(getattr(MotionSettings(), key))
        try:
            if kind is bool:
                value: Any = raw if isinstance(raw, bool) else str(raw).lower() in ("1", "true", "yes", "on")
            elif kind is int:
                value = int(raw)
            else:
                value = float(raw)
        except (TypeError, ValueError):
            raise InputError(f"{source}.{key}={raw!r}: expected a number") from None
        if kind in (int, float):
            positive = key in POSITIVE
            if not math.isfinite(value) or value < 0 or (positive and value == 0):
                raise InputError(f"{source}.{key}={raw!r}: must be a {'positive' if positive else 'non-negative'} "
                                 f"number")
        values[key] = value
    return MotionSettings(**values)


def motion_request(options: Mapping[str, Any], source: str = "motion",
                   registry: Any = None) -> tuple[MotionSettings, dict[str, Any]]:
    """The :class:`MotionSettings` and the generator's config node of a motion request.

    ``options`` may name a ``method`` (a registered ``motion_generator``:
    ``interpolation``, ``ces``, ...; default :data:`DEFAULT_METHOD`); the keys of
    :class:`MotionSettings` are checked by :func:`motion_settings`, the method's
    own (``iterations=20`` of ``ces``) by its ``Config``. Bad input is an
    :class:`InputError` naming the key; an unknown method names the available ones.
    """
    from clamber.registry import build_registry

    registry = registry or build_registry()
    given = dict(options)
    method = given.pop("method", DEFAULT_METHOD)
    names = registry.names(GROUP)
    if method not in names:
        raise InputError(f"{source}.method={method!r}: unknown motion generator; available: {', '.join(names)}")
    shared = {f.name for f in dataclasses.fields(MotionSettings)}
    settings = motion_settings({k: v for k, v in given.items() if k in shared}, source)
    node = {"name": method, **dataclasses.asdict(settings), **{k: v for k, v in given.items() if k not in shared}}
    registry.make_config(GROUP, node)          # the method's own options, checked by its Config
    return settings, node


def motion_generator(environment: Environment, robot: RobotModel, node: Mapping[str, Any],
                     registry: Any = None) -> Any:
    """The registered motion generator of a config node (``{"name": "ces", ...}``) for one environment."""
    from clamber.interfaces import PlanningContext
    from clamber.registry import build_registry

    registry = registry or build_registry()
    return registry.build(GROUP, dict(node), PlanningContext(environment, robot, 0))


def add_motion(document: dict[str, Any], environment: Environment, robot: RobotModel,
               settings: MotionSettings, source: str = "plan",
               node: Mapping[str, Any] | None = None) -> MotionResult:
    """Generate the motion of a plan document; fill ``trajectory`` (on success) and ``stats.motion``.

    ``node`` is the generator's config node (:func:`motion_request`); default
    the :data:`DEFAULT_METHOD` generator with ``settings``.
    """
    stances, actions = plan_sequence(document, environment, source)
    if node is None:
        node = {"name": DEFAULT_METHOD, **dataclasses.asdict(settings)}
    generator = motion_generator(environment, robot, node)
    result = generator.generate(stances, actions)
    if result.status == "ok":
        document["trajectory"] = trajectory_block(load_body(robot), result, settings.dt)
    else:
        document.pop("trajectory", None)
    stats = document.setdefault("stats", {})
    if isinstance(stats, dict):
        stats["motion"] = {"method": node["name"], **result.stats()}
    return result


def motion_main(argv: Sequence[str]) -> int:
    """``clamber motion PLAN.json [out=PATH] [dt=...]``: exit 0 (motion found), 1 (optimization failure), 2."""
    from clamber.formats.plan import check_writable, write_json_atomic

    from clamber.registry import build_registry

    registry = build_registry()
    allowed = {"out", "method"} | {f.name for name in registry.names(GROUP)
                                   for f in dataclasses.fields(registry.get(GROUP, name).cls.Config)} - {"name"}
    path, options = _arguments(argv, MOTION_USAGE, allowed)
    out = check_writable(options.pop("out", path), "out")
    shared = {f.name for f in dataclasses.fields(MotionSettings)} | {"method"}
    own = {key: _typed(value) for key, value in options.items() if key not in shared}  # yaml: 20, 0.1, true
    settings, node = motion_request({**{k: v for k, v in options.items() if k in shared}, **own}, "motion",
                                    registry)
    data = read_plan(path)
    result = add_motion(data.document, data.environment, data.robot, settings, path, node)
    write_json_atomic(data.document, out)
    steps = len(data.actions)
    if result.status == "ok":
        print(f"clamber: motion ({node['name']}): {len(result.q)} frames at dt={settings.dt:g} s for {steps} "
              f"transitions, {result.time_s:.2f} s -> {out}", file=sys.stderr)
        return 0
    print(f"clamber: motion ({node['name']}): optimization failure at transition {result.failed_transition}: "
          f"{result.message} -> {out}", file=sys.stderr)
    return 1


def _typed(raw: str) -> Any:
    """A command-line value as YAML reads it (``20`` an int, ``0.1`` a float, ``true`` a bool)."""
    import yaml

    try:
        return yaml.safe_load(raw)
    except yaml.YAMLError:
        return raw


def view_main(argv: Sequence[str]) -> int:
    """``clamber view PLAN.json [out=PLAN.html]``: one self-contained HTML page."""
    from clamber.formats.plan import check_writable
    from clamber_kinematics.viewer import write_viewer

    path, options = _arguments(argv, VIEW_USAGE, {"out", "meshes", "fps"})
    out = check_writable(options.get("out", str(Path(path).with_suffix(".html"))), "out")
    meshes = options.get("meshes", "collision")
    if meshes not in ("collision", "visual"):
        raise InputError(f"meshes={meshes!r}: expected collision or visual")
    try:
        fps = float(options.get("fps", 20))
    except ValueError:
        raise InputError(f"fps={options['fps']!r}: expected a number") from None
    if not fps > 0:
        raise InputError(f"fps={fps!r}: must be positive")
    data = read_plan(path)
    info = write_viewer(data, out, meshes=meshes, fps=fps)
    print(f"clamber: view: {info} -> {out}", file=sys.stderr)
    return 0


def plan_finished(document: dict[str, Any], environment: Environment, robot: RobotModel,
                  config: Mapping[str, Any]) -> None:
    """``clamber plan motion=true`` (or ``motion={dt: 0.05, ...}``): add the trajectory to the plan."""
    option = config.get("motion") if hasattr(config, "get") else None
    if not option:
        return
    stats = document.setdefault("stats", {})
    if document.get("status") != "success" or len(document.get("stances", [])) < 2:
        stats["motion"] = {"status": "skipped", "failed_transition": None, "reason": None,
                           "message": "no plan to move along"}
        return
    try:
        settings, node = motion_request(option if isinstance(option, Mapping) else {}, "motion")
        add_motion(document, environment, robot, settings, node=node)
    except InputError as exc:
        stats["motion"] = {"status": "failed", "failed_transition": None, "reason": "input", "message": str(exc)}
    result = stats.get("motion", {})
    if result.get("status") == "ok":
        print(f"clamber: motion: {result['frames']} frames", file=sys.stderr)
    else:
        print(f"clamber: motion: optimization failure at transition {result.get('failed_transition')}: "
              f"{result.get('message')}", file=sys.stderr)


__all__ = ["DEFAULT_METHOD", "add_motion", "motion_generator", "motion_main", "motion_request", "motion_settings",
           "plan_finished", "view_main"]
