"""The validator's balance LP against the planner's own criterion on the candidates a real search tests.

The planner (:class:`clamber.builtin.quasistatic.QuasiStatic`) decides balance
with static-equilibrium polygons over 4-edge pyramids and a distance query;
:mod:`clamber.validate.balance` decides the same claim with a contact-force LP
over 16-edge pyramids. The validator must never reject what the planner
accepts; it may accept a little more (its cones are larger, still inside the
exact Coulomb cones).

``python -m tests.unit.test_validate_agreement [SCENE ...]`` measures the
agreement on many scenes (the figures in docs/benchmarks.md).
"""
from __future__ import annotations

import random
import sys
import time
from collections import Counter
from typing import Iterable

from dataclasses import replace

import numpy as np

from clamber.app.cli import compose, run_plan
from clamber.builtin.quasistatic.checker import QuasiStatic
from clamber.formats.environment import Environment
from clamber.model.robot import RobotModel, load_robot
from clamber.model.geometry import distances_to_convex_polygon
from clamber.model.types import FEET, ActionType, Transition
from clamber.physics.statics import SupportPolygons
from clamber.validate.balance import reachable_equilibrium
from clamber.validate.structure import PlanContact, PlanStance, same_pose, shared_support


def record_balance_tests(monkeypatch_setattr, record: list) -> None:
    """Spy on the planner's balance test: ``record`` receives ``(transition, verdict)`` for every candidate."""
    original = QuasiStatic._balance

    def spy(self, batch):
        verdicts = original(self, batch)
        record.extend((self.context.environment, t, ok) for t, ok in zip(batch, verdicts))
        return verdicts

    monkeypatch_setattr(QuasiStatic, "_balance", spy)


def _plan_stance(stance, robot: RobotModel) -> PlanStance:
    return {c.end_effector: PlanContact(c, tuple(robot.end_effectors[c.end_effector].size)) for c in stance}


def validator_accepts(env: Environment, transition: Transition, robot: RobotModel) -> bool:
    """The validator's verdict on one transition: the LP at lift-off and at touch-down."""
    before, after = _plan_stance(transition.parent.stance, robot), _plan_stance(transition.child.stance, robot)
    support = shared_support(before, after)
    for stance in (before, after):
        torso = 0.5 * (stance[FEET[0]].contact.position[:2] + stance[FEET[1]].contact.position[:2])
        height = 0.5 * float(stance[FEET[0]].contact.position[2] + stance[FEET[1]].contact.position[2])
        if not reachable_equilibrium(support, env, torso, height + robot.com_height, robot.reach.com_offset_max):
            return False
    return True


def moves(transition: Transition) -> bool:
    """Whether the transition changes its end effector's contact (the transition model proposed a foot "step"
    onto its own pose until it dropped them, :func:`clamber.builtin.transition.null_moves`; a plan holding one
    fails the validator's ``transition`` check, not balance)."""
    ee = transition.action.end_effector
    before, after = transition.parent.stance.contacts.get(ee), transition.child.stance.contacts.get(ee)
    return before is None or after is None or not same_pose(before, after)


def real_transitions(records: Iterable[tuple[Environment, Transition, bool]]) -> list:
    return [record for record in records if moves(record[1])]


def agreement(records: Iterable[tuple[Environment, Transition, bool]], robot: RobotModel) -> Counter:
    """Counts of (planner verdict, validator verdict) pairs."""
    counts: Counter = Counter()
    for env, transition, planner in records:
        counts[(bool(planner), validator_accepts(env, transition, robot))] += 1
    return counts


def plan_and_record(scene: str, setattr_, seed: int = 0, expansions: int = 60) -> list:
    record: list = []
    record_balance_tests(setattr_, record)
    cfg, registry = compose([f"env={scene}", f"seed={seed}", "out=/dev/null", "plot=null", "progress=false",
                             f"max_expansions={expansions}", "time_limit=60"])
    run_plan(cfg, registry, quiet=True)
    return record


def planner_accepts_at(env: Environment, transition: Transition, robot: RobotModel, radius: float,
                       polygons: SupportPolygons) -> bool:
    """The planner's criterion with ``com_offset_max = radius``, by the planner's own code (polygon, distance)."""
    support = transition.child.stance if transition.action.type is ActionType.BREAK else transition.support
    polygon = polygons(support)
    if len(polygon) < 3:
        return False
    points = np.array([transition.parent.stance.feet_midpoint[:2], transition.child.stance.feet_midpoint[:2]])
    return bool(np.all(distances_to_convex_polygon(points, polygon) <= radius))


def test_validator_never_rejects_what_the_planner_accepts(monkeypatch, tmp_path):
    """walk_flat_with_wall: the candidates 25 expansions test, at the real com_offset_max (0.28 m, where all
    balance) and at 0.05 m (where about half do not): the LP never rejects what the planner accepts, and
    accepts what it rejects at most for 1 % of the candidates (its larger cones and disc polygon)."""
    monkeypatch.chdir(tmp_path)
    records = real_transitions(plan_and_record("walk_flat_with_wall", monkeypatch.setattr, expansions=25))
    sample = random.Random(0).sample(records, min(len(records), 150))
    robot = load_robot("talos")
    counts = agreement(sample, robot)
    env = sample[0][0]
    polygons = SupportPolygons(env, robot)
    small = replace(robot, reach=replace(robot.reach, com_offset_max=0.05))
    for _, transition, _ in sample:
        counts[(planner_accepts_at(env, transition, robot, 0.05, polygons),
                validator_accepts(env, transition, small))] += 1
    assert counts[(True, False)] == 0, counts
    assert counts[(True, True)] > 150 and counts[(False, False)] > 30, counts
    assert counts[(False, True)] <= 0.01 * sum(counts.values()), counts


def main(scenes: list[str], per_scene: int = 400,
         radii: tuple[float, ...] = (0.02, 0.05, 0.10, 0.15)) -> None:  # pragma: no cover - docs/benchmarks.md
    robot = load_robot("talos")
    total: Counter = Counter()
    for scene in scenes:
        name, _, seed = scene.partition(":")
        started = time.perf_counter()
        patched: list = []

        def setattr_(owner, attribute, value):
            patched.append((owner, attribute, getattr(owner, attribute)))
            setattr(owner, attribute, value)

        records = plan_and_record(name, setattr_, seed=int(seed or 0), expansions=80)
        for owner, attribute, value in reversed(patched):
            setattr(owner, attribute, value)
        null = len(records) - len(records := real_transitions(records))
        sample = random.Random(0).sample(records, min(len(records), per_scene))
        counts = agreement(sample, robot)                       # the real radius, the planner's real verdicts
        env = sample[0][0]
        polygons = SupportPolygons(env, robot)
        for radius in radii:                                    # the same claim at smaller reachable CoM discs
            scaled = replace(robot, reach=replace(robot.reach, com_offset_max=radius))
            for _, transition, _ in sample:
                counts[(planner_accepts_at(env, transition, robot, radius, polygons),
                        validator_accepts(env, transition, scaled))] += 1
        total += counts
        n = sum(counts.values())
        print(f"{scene:20s} {n:5d} checks  both accept {counts[(True, True)]:5d}  both reject "
              f"{counts[(False, False)]:5d}  planner only {counts[(True, False)]:3d}  validator only "
              f"{counts[(False, True)]:3d}  (null moves left out: {null}; {time.perf_counter() - started:.0f} s)",
              flush=True)
    n = sum(total.values())
    print(f"{'all':20s} {n:5d} checks  both accept {total[(True, True)]:5d}  both reject "
          f"{total[(False, False)]:5d}  planner only {total[(True, False)]:3d}  validator only "
          f"{total[(False, True)]:3d}  agreement {(total[(True, True)] + total[(False, False)]) / n:.4f}")


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1:] or ["flat", "stairs", "walk_flat_with_wall", "random_surfaces:0", "random_surfaces:1",
                          "rubble_field", "rubble_corridor", "slope_25", "steep_slope", "two_corridor:0"])
