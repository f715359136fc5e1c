"""RA's anytime deepening (``planner.deepening``, :class:`clamber_library.repair.Effort`).

When a pass over every candidate finds no plan, RA repairs again the adaptations the pass left
``unrepaired`` with a larger effort (a wider radius, more alternatives a step, more steps tried, farther
foot nudges); ``library_exhausted`` only after the deepest pass, with a final verdict for every
adaptation of every candidate; a stop during a deeper pass is a ``timeout``.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from clamber.model.robot import load_robot
from clamber.model.types import LEFT_FOOT
from clamber.scenes import load_scene

from clamber_library.planner import LIBRARY_EXHAUSTED, RetrieveAndAdapt
from clamber_library.repair import ALTERNATIVES, BUDGET, NUDGES, Effort, nudged_contacts
from tests.unit.test_library_planners import _plan


@pytest.fixture(scope="module")
def twenty(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the fixed 20-plan library kept with the tests (``data/library_20_quasistatic.sqlite``)."""
    path = tmp_path_factory.mktemp("library") / "twenty.sqlite"
    shutil.copyfile(Path(__file__).parent / "data" / "library_20_quasistatic.sqlite", path)
    return path


def test_an_effort_level_widens_the_radius_and_multiplies_the_rest() -> None:
    base = Effort(0.15)
    assert base == Effort(0.15, ALTERNATIVES, BUDGET, 1) and base.deeper(0, 0.05) == base
    assert base.deeper(1, 0.05) == Effort(pytest.approx(0.20), ALTERNATIVES, BUDGET, 2)
    assert base.deeper(3, 0.05) == Effort(pytest.approx(0.30), 3 * ALTERNATIVES, 3 * BUDGET, 4)


def test_a_farther_nudge_reach_adds_the_scaled_nudges_after_the_first() -> None:
    environment = load_scene("walk_flat_with_wall", 0)
    robot = load_robot("talos")
    foot = environment.start[LEFT_FOOT]
    near = nudged_contacts(foot, environment, robot)
    far = nudged_contacts(foot, environment, robot, reach=2)
    assert len(near[0]) == len(NUDGES) and len(far[0]) == 2 * len(NUDGES)   # flat ground: every nudge lands
    np.testing.assert_array_equal(far[0][:len(NUDGES)], near[0])
    reach = np.linalg.norm(far[0][:, :2] - foot.position[:2], axis=1)
    assert reach[:len(NUDGES)].max() == pytest.approx(0.06 * np.sqrt(2))
    assert reach[len(NUDGES):].max() == pytest.approx(0.12 * np.sqrt(2))


def test_a_candidate_the_first_pass_leaves_unrepaired_is_found_by_a_deeper_pass(twenty: Path) -> None:
    environment = load_scene("random_surfaces", 100002)   # solved by the 20 plans, quasi-static, radius 0.15
    overrides = ["experiment=ch4_library", "feasibility=[quasistatic]", "planner=ra", "planner.motion=''",
                 f"plan_library.path={twenty}", "planner.repair_radius=0", "planner.deepening_radius=0.15"]
    plan, outcome = _plan([*overrides, "planner.deepening=1"], environment)
    stats = outcome.stats
    assert outcome.status == "success" and plan["stats"]["validation"] == "passed"
    assert stats["adaptation"]["effort_level"] == 1 and stats["adaptation"]["steps_replaced"] >= 1
    assert [p["level"] for p in stats["passes"]] == [0, 1]
    assert stats["passes"][0]["tried"] == stats["candidates"] and stats["passes"][0]["unrepaired"] >= 1
    assert stats["passes"][1]["radius"] == pytest.approx(0.15)
    _, alone = _plan([*overrides, "planner.deepening=0"], environment)   # the first pass alone: exhausted
    assert alone.status == LIBRARY_EXHAUSTED and len(alone.stats["passes"]) == 1
    first, at_once = _plan([*overrides, "planner.repair_radius=0.15"], environment)   # found in the first pass
    assert at_once.status == "success" and first["stats"]["validation"] == "passed"
    assert at_once.stats["adaptation"]["effort_level"] == 0 and len(at_once.stats["passes"]) == 1
    assert at_once.stats["passes"][0]["tried"] == at_once.stats["tried"] >= 1


def test_exhaustion_comes_after_the_deepest_pass_with_a_verdict_for_every_adaptation(twenty: Path) -> None:
    environment = load_scene("random_surfaces", 100000)   # none of the 20 plans fits under the IK check
    plan, outcome = _plan(["experiment=ch4_library", "planner=ra", "planner.motion=''",
                           f"plan_library.path={twenty}", "planner.deepening=2"], environment)
    stats = outcome.stats
    assert outcome.status == LIBRARY_EXHAUSTED and plan["stats"]["validation"] == "passed"
    assert stats["tried"] == stats["candidates"] == 11
    assert sum(stats["failures"].values()) == 2 * 11   # one final verdict per adaptation of every candidate
    passes = stats["passes"]
    assert [p["level"] for p in passes] == [0, 1, 2]   # both deeper passes ran to their end
    for before, after in zip(passes, passes[1:]):
        assert after["tried"] == before["unrepaired"] and after["unrepaired"] <= after["tried"]
    unrepaired = sum(n for reason, n in stats["failures"].items() if reason.endswith(":unrepaired"))
    assert unrepaired == passes[-1]["unrepaired"] > 0


def test_a_stop_during_a_deeper_pass_is_a_timeout_not_an_exhaustion(twenty: Path, monkeypatch) -> None:
    checked: list[float] = []
    original = RetrieveAndAdapt._check

    def check(self, method, adapted, failures, cache, deadline, stop, effort, unrepaired):   # noqa: ANN001
        checked.append(effort.radius)
        if effort.radius > 0.15:            # the first check of the deeper pass: stop after it
            self._stop.set()
        return original(self, method, adapted, failures, cache, deadline, stop, effort, unrepaired)

    def plan(self, limits):   # noqa: ANN001
        self._stop = limits.stop
        return planned(self, limits)

    planned = RetrieveAndAdapt.plan
    monkeypatch.setattr(RetrieveAndAdapt, "_check", check)
    monkeypatch.setattr(RetrieveAndAdapt, "plan", plan)
    environment = load_scene("random_surfaces", 100000)
    plan_document, outcome = _plan(["experiment=ch4_library", "planner=ra", "planner.motion=''",
                                    f"plan_library.path={twenty}", "planner.deepening=2"], environment)
    assert outcome.status == "timeout" and plan_document["stats"]["validation"] == "passed"
    assert "deepening pass 1 after 1 of the" in outcome.message and "interrupted" in outcome.message
    assert [p["level"] for p in outcome.stats["passes"]] == [0, 1] and outcome.stats["passes"][1]["tried"] == 1
    assert checked.count(pytest.approx(0.2)) == 1


def test_a_repair_asks_its_stop_before_each_step_and_stops_without_a_verdict() -> None:
    from collections import Counter

    from clamber.app.cli import compose
    from clamber.app.compose import build_planner, robot_of
    from clamber.model.types import Action, ActionType, Contact
    from clamber_library.repair import RepairStopped, StepCache, repair

    environment = load_scene("walk_flat_with_wall", 0)
    cfg, registry = compose(["plot=null", "progress=false", "experiment=ch4_library", "feasibility=[quasistatic]",
                             "planner=ra", "planner.motion=''"])
    planner = build_planner(cfg, registry, environment, robot_of(cfg))
    pipeline = planner.pipeline
    start = environment.start
    far = start.replace(Contact(LEFT_FOOT, start[LEFT_FOOT].position + np.array([0.0, 3.0, 0.0]),
                                start[LEFT_FOOT].rotation, 0))   # out of reach: a repair that fails
    asked: list[int] = []
    args = ([start, far], [Action(LEFT_FOOT, ActionType.MOVE)], environment, planner.context.robot,
            pipeline.transition, pipeline.checkers, 0.15)
    assert repair(*args, Counter(), cache=StepCache(), stop=lambda: asked.append(1) is not None) is None
    assert len(asked) >= 1   # asked before the step was expanded
    with pytest.raises(RepairStopped, match="after 0 steps tried"):
        repair(*args, Counter(), cache=StepCache(), stop=lambda: True)


def test_an_interrupt_inside_a_repair_stops_it_without_a_verdict(twenty: Path, monkeypatch) -> None:
    """The stop comes while a repair is checking steps (at the 40th call of the quasi-static checker): the
    repair stops before its next step (``repair_stopped``: no verdict on that plan) and RA times out."""
    from clamber.builtin.quasistatic.checker import QuasiStatic

    calls: list[int] = []
    stops: list = []   # the planner's stop event
    checked, planned = QuasiStatic.reject, RetrieveAndAdapt.plan

    def reject(self, transitions):   # noqa: ANN001
        calls.append(len(transitions))
        if len(calls) == 40:
            stops[0].set()
        return checked(self, transitions)

    def plan(self, limits):   # noqa: ANN001
        stops.append(limits.stop)
        return planned(self, limits)

    monkeypatch.setattr(QuasiStatic, "reject", reject)
    monkeypatch.setattr(RetrieveAndAdapt, "plan", plan)
    environment = load_scene("random_surfaces", 100000)
    plan_document, outcome = _plan(["experiment=ch4_library", "feasibility=[quasistatic]", "planner=ra",
                                    "planner.motion=''", f"plan_library.path={twenty}"], environment)
    assert outcome.status == "timeout" and "interrupted" in outcome.message
    assert plan_document["stats"]["validation"] == "passed"
    assert sum(n for reason, n in outcome.stats["failures"].items() if reason.endswith(":repair_stopped")) == 1
