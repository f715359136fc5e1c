"""What every strategy shares: a ``Config`` dataclass with a registry name, and a context.

A strategy is built once per planning problem as ``Strategy(config, context)``;
nothing is looked up per edge. Capabilities are class data.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from clamber.model.robot import RobotModel
from clamber.model.types import Environment

if TYPE_CHECKING:
    from clamber.model.extensions import StateExtension
    from clamber.physics.statics import SupportPolygons


@dataclass
class StrategyConfig:
    """Base of every strategy's config; ``name`` is the registry name (Hydra group option)."""

    name: str = "???"


class StrategyBuilder(Protocol):
    """What builds strategies by registry name (the registry): ``build(group, node, context)``, where
    ``node`` is a mapping with ``name`` and the strategy's options, checked like the config's."""

    def build(self, group: str, node: Any, context: "PlanningContext") -> "Strategy": ...


@dataclass
class PlanningContext:
    """The problem a strategy is built for: environment, robot, seeded random generator.

    ``friction_edges`` is the generator count of the inner friction pyramids of
    the shared :attr:`support_polygons` (8: a foot on a slope of up to
    atan(μ cos 22.5°), 24.8° for μ = 0.5, balances whatever its heading; the
    4-edge pyramid along the contact axes holds only 19.5° along its diagonals).
    """

    environment: Environment
    robot: RobotModel
    seed: int = 0
    friction_edges: int = 8
    strategies: StrategyBuilder | None = None
    rng: np.random.Generator = field(init=False)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    @cached_property
    def support_polygons(self) -> "SupportPolygons":
        """Static-equilibrium polygons of contact sets, shared by every strategy of this problem."""
        from clamber.physics.statics import SupportPolygons

        return SupportPolygons(self.environment, self.robot, edges=self.friction_edges)


class Strategy:
    """Base class of every pluggable strategy.

    Subclasses define a nested ``Config`` dataclass (subclass of
    :class:`StrategyConfig`) whose ``name`` default is the registry name, and
    declare in ``extensions`` every typed value they attach to states
    (:class:`~clamber.model.extensions.StateExtension`; shown by ``clamber
    plugins``, held to by :func:`clamber.testing.check_state_extensions`).
    """

    Config: ClassVar[type[StrategyConfig]] = StrategyConfig
    extensions: ClassVar[tuple["StateExtension[Any]", ...]] = ()

    def __init__(self, config: StrategyConfig, context: PlanningContext) -> None:
        self.config = config
        self.context = context
