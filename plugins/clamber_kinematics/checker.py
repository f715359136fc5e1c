"""The whole-body kinematics checker: IK at the two critical configurations of a transition (Ch. III §3.3).

For a transition of end effector ``e`` from stance ``S`` to stance ``S'`` with
support ``S \\ {e}``:

1. lift-off: the support on its poses and ``e`` at its old pose lifted ``lift``
   (m) along its surface normal (no target for a palm being added);
2. touch-down: the support on its poses and ``e`` ``lift`` above its new pose
   (nothing for a palm being broken: the lift-off configuration is the child's).

Both are solved by :class:`~clamber_kinematics.stances.StanceSolver` (placo)
with joint limits and the CoM inside the support's static-equilibrium polygon
as constraints, then checked for environment and self collisions. The
lift-off configuration depends only on the parent state and ``e``, so it is
solved once per expansion and end effector, together with what every candidate
of that expansion moving ``e`` shares (:class:`~clamber_kinematics.stances.Support`:
the support's targets, polygon and CoM height): a touch-down solve then only
retargets the moving end effector of the one placo solver built for the
problem. The solves warm-start from the parent state's configuration (its
:data:`JOINT_CONFIGURATION`) and each accepted child gets its touch-down
configuration there (the start state's is solved on first use).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from clamber.interfaces import FeasibilityChecker, StrategyConfig
from clamber.model.extensions import StateExtension
from clamber.model.types import ActionType, State, Transition
from clamber.interfaces.options import option
from clamber_kinematics.collision import CollisionScene
from clamber_kinematics.ik import IKSettings
from clamber_kinematics.model import load_body
from clamber_kinematics.stances import StanceSolver, Support, heading_of

#: parent states whose :class:`Move` are kept (some 2 kB each) before the cache is cleared
MOVES_KEPT = 20_000

JOINT_CONFIGURATION: StateExtension[np.ndarray] = StateExtension(
    "kinematics_q", np.ndarray,
    "pinocchio configuration (base m + quaternion, joints rad) solved at touch-down (lift-off for a break): "
    "the warm start of the state's expansion")


@dataclass
class KinematicsConfig(StrategyConfig):
    """Options of the ``kinematics`` checker.

    Attributes
    ----------
    lift
        Height (m) of the moving end effector above its surface at the critical configurations.
    max_iterations
        QP iterations per solve (warm-started solves need 2–5).
    position_tolerance, orientation_tolerance
        Largest contact error (m, rad) of a converged solve.
    com_margin
        How far (m) inside the support polygon the CoM must stay.
    self_collision, env_collision
        Enable the collision tests.
    env_clearance
        How deep (m) an end-effector body may touch a surface (resting on it).
    diagnose
        Tell joint-limit and balance failures from plain unreachability (a few
        extra iterations per rejected candidate); off: every failure is ``ik``.
    """

    name: str = "kinematics"
    lift: float = option(0.05, ge=0)
    max_iterations: int = option(8, ge=1)
    position_tolerance: float = option(5e-4, gt=0)
    orientation_tolerance: float = option(5e-3, gt=0)
    com_margin: float = option(0.01, ge=0)
    self_collision: bool = True
    env_collision: bool = True
    env_clearance: float = option(0.005, ge=0)
    diagnose: bool = True


@dataclass
class Critical:
    """A solved critical configuration: rejection reason (None: feasible), configuration, CoM."""

    reason: str | None
    q: np.ndarray | None
    com: np.ndarray | None = None


@dataclass
class Move:
    """What the candidates of one parent state moving one end effector share: the support (None when
    its polygon is empty: every such candidate is rejected for ``balance``) and the lift-off
    configuration (solved when the first of them is checked)."""

    support: Support | None
    lift: Critical | None = None


class Kinematics(FeasibilityChecker):
    """Whole-body IK reachability, joint limits, self/environment collision and balance (Ch. III §3.3)."""

    Config = KinematicsConfig
    cost_rank = 10.0
    reasons = ("ik", "joint_limits", "balance", "self_collision", "env_collision")
    extensions = (JOINT_CONFIGURATION,)

    def __init__(self, config: KinematicsConfig, context: Any) -> None:
        super().__init__(config, context)
        robot, env = context.robot, context.environment
        self.body = load_body(robot)
        settings = IKSettings(max_iterations=config.max_iterations,
                              position_tolerance=config.position_tolerance,
                              orientation_tolerance=config.orientation_tolerance,
                              com_margin=config.com_margin)
        self.solver = StanceSolver(self.body, robot, env, settings, context.support_polygons)
        self.scene = CollisionScene(self.body, env, clearance=config.env_clearance)
        # by parent state, cleared when full: a state expanded again after that solves its lift-off
        # configurations again (the same up to the last bits: placo's results depend on the history
        # of its task list); strong references, so that states need not support weak ones
        self._moves: dict[State, dict[str, Move]] = {}
        self._start: dict[State, Critical] = {}
        self.timings: list[float] = []          # seconds per checked candidate (benchmarks)
        self.solved: list[bool] = []            # whether that candidate needed a solve (not only cached ones)
        self.record_timings = False

    # ------------------------------------------------------------------ interface

    def reject(self, transitions: Sequence[Transition]) -> list[str | None]:
        out: list[str | None] = []
        ik = self.solver.ik
        for transition in transitions:
            if self.record_timings:
                solves, start = ik.solves, time.perf_counter()
                out.append(self.check(transition))
                self.timings.append(time.perf_counter() - start)
                self.solved.append(ik.solves > solves)
            else:
                out.append(self.check(transition))
        return out

    def check(self, transition: Transition) -> str | None:
        """The rejection reason of one transition, or None (its child then holds its :data:`JOINT_CONFIGURATION`)."""
        config: KinematicsConfig = self.config  # type: ignore[assignment]
        ee, kind = transition.action.end_effector, transition.action.type
        move = self._move(transition.parent, ee, transition)
        support = move.support
        if support is None:
            return "balance"
        lift = move.lift
        if lift is None:
            lift = move.lift = self._lift_off(transition.parent, ee, support)
        if lift.reason is not None:
            return lift.reason
        if kind is ActionType.BREAK:
            self._store(transition.child, lift.q)
            return None
        contact = transition.contact
        assert contact is not None
        extra = {ee: self.solver.target(contact, config.lift)}
        heading = heading_of(transition.child.stance)
        result = self.solver.solve(lift.q, support, extra, heading=heading)  # type: ignore[arg-type]
        reason = self._verdict(result, support, extra, heading)
        if reason is None:
            self._store(transition.child, result.q)
        return reason

    # ------------------------------------------------------------------ helpers

    def _verdict(self, result: Any, support: Support, extra: Any, heading: float) -> str | None:
        config: KinematicsConfig = self.config  # type: ignore[assignment]
        if not result.converged:
            if not config.diagnose:
                return "ik"
            return self.solver.diagnose(result, support, extra, heading=heading)
        if not self.solver.com_inside(result.com, support.polygon):
            return "balance"
        return self.scene.check(result.q, config.self_collision, config.env_collision)

    def _store(self, state: State, q: np.ndarray | None) -> None:
        assert q is not None
        state.attach(JOINT_CONFIGURATION, q)

    def parent_configuration(self, state: State) -> Critical:
        """The configuration of a state: its :data:`JOINT_CONFIGURATION`, or (start state) a solved one."""
        q = state.get(JOINT_CONFIGURATION)
        if q is not None:
            return Critical(None, np.asarray(q, dtype=float))
        cached = self._start.get(state)
        if cached is None:
            result = self.solver.stance_configuration(state.stance)
            if not result.converged:
                cached = Critical("ik", None)
            else:
                reason = self.scene.check(result.q, self.config.self_collision,  # type: ignore[attr-defined]
                                          self.config.env_collision)  # type: ignore[attr-defined]
                cached = Critical(reason, result.q if reason is None else None, result.com)
            self._start[state] = cached
            if cached.reason is None:
                self._store(state, cached.q)
        return cached

    def _move(self, parent: State, ee: str, transition: Transition) -> Move:
        """The :class:`Move` of ``parent`` and ``ee`` (made on first use)."""
        moves = self._moves.get(parent)
        if moves is None:
            if len(self._moves) >= MOVES_KEPT:
                self._moves.clear()
            moves = self._moves[parent] = {}
        move = moves.get(ee)
        if move is None:
            stance = transition.support
            polygon = self.solver.polygon(stance)
            move = moves[ee] = Move(self.solver.support(stance, polygon) if len(polygon) >= 3 else None)
        return move

    def _lift_off(self, parent: State, ee: str, support: Support) -> Critical:
        config: KinematicsConfig = self.config  # type: ignore[assignment]
        base = self.parent_configuration(parent)
        if base.reason is not None:
            return Critical(base.reason, None)
        stance = parent.stance
        extra = {ee: self.solver.target(stance[ee], config.lift)} if ee in stance else None
        heading = heading_of(stance)
        result = self.solver.solve(base.q, support, extra, heading=heading)  # type: ignore[arg-type]
        reason = self._verdict(result, support, extra, heading)
        return Critical(reason, result.q if reason is None else None, result.com)


__all__ = ["JOINT_CONFIGURATION", "Critical", "Kinematics", "KinematicsConfig", "Move"]
