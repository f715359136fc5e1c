"""The hook specifications of clamber: the only place plugins plug in.

A plugin is a module (or object) implementing some of these hooks, registered
under the ``clamber.plugins`` entry-point group. Each registration hook returns
``{name: class}``; the name is what users select in the config
(``heuristic=<name>``). The built-in plugins implement the very same hooks.

Every class must subclass the interface of its group and carry a nested
``Config`` dataclass whose ``name`` field defaults to the registered name.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Sequence

import pluggy

if TYPE_CHECKING:
    from clamber.data.spec import DatasetSpec
    from clamber.interfaces.surface_source import SurfaceSource
    from clamber.interfaces import (
        CapturabilityModel,
        EdgeCost,
        FeasibilityChecker,
        Heuristic,
        MotionGenerator,
        PlanLibrary,
        Planner,
        SearchAlgorithm,
        Segmenter,
        TransitionModel,
        TraversabilityModel,
    )
    from clamber.model.robot import RobotModel
    from clamber.model.types import Environment

PROJECT = "clamber"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def clamber_search_algorithms() -> "dict[str, type[SearchAlgorithm]]":
    """Graph-search algorithms (config group ``search``), e.g. ANA* (Alg. 1), A*."""


@hookspec
def clamber_heuristics() -> "dict[str, type[Heuristic]]":
    """Cost-to-go heuristics (config group ``heuristic``), e.g. Eq. 3.3, Eq. 6.7."""


@hookspec
def clamber_edge_costs() -> "dict[str, type[EdgeCost]]":
    """Edge costs (config group ``edge_cost``), e.g. Eq. 3.2."""


@hookspec
def clamber_feasibility_checkers() -> "dict[str, type[FeasibilityChecker]]":
    """Feasibility checkers (config group ``feasibility``, a list run cheapest first)."""


@hookspec
def clamber_transition_models() -> "dict[str, type[TransitionModel]]":
    """Transition models (config group ``transition``), e.g. Fig. 3.1's foot/palm model."""


@hookspec
def clamber_planners() -> "dict[str, type[Planner]]":
    """Planning pipelines (config group ``planner``), e.g. plain PFS."""


@hookspec
def clamber_motion_generators() -> "dict[str, type[MotionGenerator]]":
    """Whole-body motion generators (config group ``motion_generator``): a joint trajectory through a
    contact sequence, e.g. per-frame IK along interpolated swings, Ch. IV's CES optimisation."""


@hookspec
def clamber_plan_libraries() -> "dict[str, type[PlanLibrary]]":
    """Plan libraries (config group ``plan_library``): store, cluster and retrieve plans (Ch. IV, Algs. 2–3)."""


@hookspec
def clamber_capturability_models() -> "dict[str, type[CapturabilityModel]]":
    """Capturability models (config group ``capturability``): P(capturable) of capture problems (Ch. VII)."""


@hookspec
def clamber_traversability_models() -> "dict[str, type[TraversabilityModel]]":
    """Traversability models (config group ``traversability``): ``|Γ+|`` of torso windows per mode (Ch. V)."""


@hookspec
def clamber_segmenters() -> "dict[str, type[Segmenter]]":
    """Segmenters (config group ``segmenter``): a guiding path cut into PFS / RA segments (Ch. V §5.7)."""


@hookspec
def clamber_config_searchpath() -> "list[str]":
    """Extra Hydra search-path entries (``pkg://module`` or ``file://dir``) holding YAML presets."""


@hookspec
def clamber_config_options() -> "type":
    """A dataclass of the top-level ``clamber plan`` options this plugin adds (typed, with defaults).

    Its fields become keys of the composed config (``motion: bool = False`` gives
    ``clamber plan motion=true``), checked like every other option; the plugin
    reads them back from ``config`` in :func:`clamber_plan_finished`. A key of
    clamber's own config, or one that another plugin declares, is an error.
    """


@hookspec
def clamber_commands() -> "dict[str, Callable[[Sequence[str]], int]]":
    """Extra ``clamber <command>`` sub-commands: ``{name: main(argv) -> exit status}``.

    ``clamber --help`` lists each with its plugin and the first line of the
    function's docstring (best a usage line: ``clamber view PLAN.json [out=..]``).

    A command raises :class:`clamber.errors.InputError` for bad input; the CLI
    prints it as one line and exits 2.
    """


@hookspec
def clamber_datasets() -> "dict[str, DatasetSpec]":
    """Data kinds for ``clamber datagen KIND`` and ``clamber train KIND``: ``{kind: DatasetSpec}``.

    The spec gives the domain part (make one shard from its seed, the kind's
    options, check a shard, train from a data folder); the core driver
    (:mod:`clamber.data`) shards, resumes, runs the backends and writes the manifest.
    """


@hookspec
def clamber_evaluations() -> "dict[str, Callable[[Sequence[str]], int]]":
    """Kinds of ``clamber evaluate KIND ...``: ``{kind: main(argv) -> exit status}``.

    ``argv`` is what follows the kind (``clamber evaluate dynamics data=DIR``,
    ``clamber evaluate capturability plan.json``). The docstring's first line
    is the kind's usage line in ``clamber evaluate --help``. Bad input raises
    :class:`clamber.errors.InputError` (one line, exit 2).
    """


@hookspec
def clamber_surface_sources() -> "dict[str, type[SurfaceSource] | SurfaceSource]":
    """Readers for ``clamber surfaces INPUT``: ``{suffix or kind name: SurfaceSource}``.

    A key starting with ``.`` is a file suffix (``.bag``), chosen by the input's
    name; any other key is a kind name, chosen with ``kind=NAME``. The source's
    one method, ``read(path, options) -> SceneGeometry``, gives points and
    optionally triangles (:mod:`clamber.interfaces.surface_source`).
    """


@hookspec
def clamber_plan_finished(document: "dict[str, Any]", environment: "Environment", robot: "RobotModel",
                          config: "dict[str, Any]") -> None:
    """Called once a plan document is built, before it is validated and written.

    A plugin may add optional SPEC §2 blocks (``trajectory``, ``dynamics``) or
    statistics when its options in ``config`` ask for it; it must not change
    the stances.
    """
