"""The order in which RA tries the candidates (:mod:`clamber_library.trial_order`) and what RA claims with it.

The clusters of Alg. 3's order are visited round robin, ``planner.cluster_patience`` members at a time:
a permutation of Alg. 3's order (every candidate is tried before ``library_exhausted``), each cluster's
members in their Alg. 3 order, ``cluster_patience=0`` Alg. 3's order itself. An adapted plan that
places a contact near a dead end of the earlier repairs (:class:`clamber_library.repair.StepCache`) is
checked after the others, and still checked: ``library_exhausted`` counts a failure for every
adaptation of every candidate.
"""
from __future__ import annotations

import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from clamber.app.cli import compose
from clamber.app.compose import build_planner, robot_of
from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.model.types import LEFT_FOOT, RIGHT_FOOT, Action, ActionType, Contact, Stance
from clamber.scenes import load_scene

from clamber_library.library import SqliteConfig, SqlitePlanLibrary
from clamber_library.planner import LIBRARY_EXHAUSTED
from clamber_library.repair import StepCache, repair
from clamber_library.store import PlanStore
from clamber_library.trial_order import interleaved_order
from tests.unit.test_library_planners import _plan

CLUSTERS = [5, 5, 5, 7, 7, 9, 5]   # cluster 5's last member after the others, as a "best" order can leave it


def test_patience_two_visits_each_cluster_two_members_at_a_time() -> None:
    assert interleaved_order(CLUSTERS, 2) == [0, 1, 3, 4, 5, 2, 6]


def test_patience_one_is_a_round_robin_and_zero_is_alg3s_order() -> None:
    assert interleaved_order(CLUSTERS, 1) == [0, 3, 5, 1, 4, 2, 6]
    assert interleaved_order(CLUSTERS, 0) == list(range(len(CLUSTERS)))
    assert interleaved_order(CLUSTERS, 3) == [0, 1, 2, 3, 4, 5, 6]
    assert interleaved_order([], 2) == []


@pytest.mark.parametrize("patience", [1, 2, 3, 5])
def test_the_order_is_a_permutation_keeping_each_clusters_members_in_order(patience: int) -> None:
    rng = np.random.default_rng(patience)
    clusters = rng.integers(0, 6, size=60).tolist()
    order = interleaved_order(clusters, patience)
    assert sorted(order) == list(range(60))
    for cluster in set(clusters):
        members = [k for k in order if clusters[k] == cluster]
        assert members == sorted(members)
    firsts = [order.index(clusters.index(c)) for c in dict.fromkeys(clusters)]
    assert firsts == sorted(firsts)   # the clusters' first turns keep Alg. 3's cluster order


def test_a_negative_patience_is_refused() -> None:
    with pytest.raises(ValueError, match="patience"):
        interleaved_order(CLUSTERS, -1)


def test_the_lazy_candidates_give_their_clusters_unbuilt_and_build_out_of_order() -> None:
    environment = load_scene("random_surfaces", 100002)
    library = SqlitePlanLibrary(SqliteConfig(), PlanningContext(environment, load_robot("talos")))
    candidates = library.candidates(environment)
    clusters = candidates.cluster_ids
    assert len(clusters) == len(candidates) and not candidates._built
    order = interleaved_order(clusters, 2)
    jumped = [candidates[k] for k in order[:12]]
    assert [c.cluster for c in jumped] == [clusters[k] for k in order[:12]]
    built = set(candidates._built)   # what a jump builds: the plan read and the next of its cluster in one batch
    expected: set[int] = set()
    for k in order[:12]:
        if k not in expected:
            expected |= {j for j in range(k, min(k + candidates.BATCH, len(clusters)))
                         if j not in expected and clusters[j] == clusters[k]}
    assert built == expected and len(built) < len(clusters)
    in_order = SqlitePlanLibrary(SqliteConfig(), PlanningContext(environment, load_robot("talos"))).candidates(
        environment)
    for k, got in zip(order[:12], jumped):
        want = in_order[k]
        assert (got.plan_id, got.cluster, got.score) == (want.plan_id, want.cluster, want.score)
        for a, b in zip(got.plan.stances, want.plan.stances):
            assert a.key() == b.key()


@pytest.fixture(scope="module")
def twenty(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of ``data/library_20_quasistatic.sqlite``: 20 plans of a fixed library, kept with the tests.

    They are the first 20 plans of the library shipped until the library was rebuilt with the whole-body
    IK check (quasi-static PFS plans of random_surfaces seeds 0–19), so that the counts below do not move
    when the shipped library changes.
    """
    path = tmp_path_factory.mktemp("library") / "twenty.sqlite"
    shutil.copyfile(Path(__file__).parent / "data" / "library_20_quasistatic.sqlite", path)
    store = PlanStore(path, robot="talos")
    assert len(store) == 20
    store.close()
    return path


def test_with_clusters_interleaved_ra_still_tries_every_candidate_before_it_is_exhausted(twenty: Path) -> None:
    environment = load_scene("walk_flat_with_wall", 0)   # goal 1.2 m ahead: no 2-4 m plan fits it
    plan, outcome = _plan(["experiment=ch4_library", "planner=ra", "planner.motion=''",
                           f"plan_library.path={twenty}", "planner.cluster_patience=2"], environment)
    assert outcome.status == LIBRARY_EXHAUSTED and plan["stats"]["validation"] == "passed"
    assert outcome.stats["candidates"] == 14 and outcome.stats["tried"] == 14


def _foot(ee: str, x: float, y: float = 0.0) -> Contact:
    return Contact(ee, np.array([x, y, 0.0]), np.eye(3), 0)


def test_a_plan_placing_a_contact_near_a_recorded_dead_end_of_the_same_foot_is_near_it() -> None:
    cache = StepCache()
    assert not cache.near_dead_end([], [], 0.12) and cache.dead_ends == 0
    cache.add_dead_end(_foot(LEFT_FOOT, 1.0, 0.1))
    start = Stance({LEFT_FOOT: _foot(LEFT_FOOT, 0.0, 0.1), RIGHT_FOOT: _foot(RIGHT_FOOT, 0.0, -0.1)})
    left = start.replace(_foot(LEFT_FOOT, 1.1, 0.1))          # 0.10 from the dead end
    right = left.replace(_foot(RIGHT_FOOT, 1.0, 0.1))         # the dead end's place, but the other foot
    moves = [Action(LEFT_FOOT, ActionType.MOVE), Action(RIGHT_FOOT, ActionType.MOVE)]
    assert cache.dead_ends == 1
    assert cache.near_dead_end([start, left, right], moves, 0.12)
    assert not cache.near_dead_end([start, left, right], moves, 0.05)
    assert not cache.near_dead_end([start, left, right], moves, 0.0)   # 0: nothing deferred
    assert not cache.near_dead_end([left, right], moves[1:], 0.12)    # only the right foot is placed
    broken = Stance({RIGHT_FOOT: right[RIGHT_FOOT]})
    assert not cache.near_dead_end([right, broken], [Action(LEFT_FOOT, ActionType.BREAK)], 0.12)
    assert not cache.near_dead_end([start, left, right], moves, 0.12, count=2)
    cache.add_dead_end(_foot(LEFT_FOOT, 1.0, 0.1))              # the same place again: counts twice
    assert cache.dead_ends == 2 and cache.near_dead_end([start, left, right], moves, 0.12, count=2)
    assert not cache.near_dead_end([start, left, right], moves, 0.12, count=3)


def test_a_failed_repair_records_the_step_it_found_no_way_for_as_a_dead_end() -> None:
    environment = load_scene("walk_flat_with_wall", 0)
    cfg, registry = compose(["plot=null", "progress=false", "experiment=ch4_library", "planner=ra",
                                    "planner.motion=''"])
    planner = build_planner(cfg, registry, environment, robot_of(cfg))
    start = environment.start
    far = start.replace(Contact(LEFT_FOOT, start[LEFT_FOOT].position + np.array([0.0, 3.0, 0.0]),
                                start[LEFT_FOOT].rotation, 0))   # 3 m to the side: out of reach
    cache = StepCache()
    repaired = repair([start, far], [Action(LEFT_FOOT, ActionType.MOVE)], environment, planner.context.robot,
                      planner.pipeline.transition, planner.pipeline.checkers, 0.15, Counter(), cache=cache)
    assert repaired is None and cache.dead_ends == 1
    assert cache.near_dead_end([start, far], [Action(LEFT_FOOT, ActionType.MOVE)], 0.01)


def test_deferred_adaptations_are_checked_before_the_library_is_exhausted(twenty: Path) -> None:
    environment = load_scene("random_surfaces", 100007)   # none of the 20 plans fits; 1 adaptation deferred
    plan, outcome = _plan(["experiment=ch4_library", "planner=ra", "planner.motion=''",
                           f"plan_library.path={twenty}"], environment)
    stats = outcome.stats
    assert outcome.status == LIBRARY_EXHAUSTED and plan["stats"]["validation"] == "passed"
    assert stats["tried"] == stats["candidates"] == 13
    assert stats["deferred"] == stats["deferred_tried"] == 1
    assert sum(stats["failures"].values()) == 2 * 13   # every adaptation of every candidate failed, for a reason


def test_a_deferred_adaptation_can_be_the_plan_found(twenty: Path) -> None:
    environment = load_scene("random_surfaces", 100002)   # solved by the 20 plans under the quasi-static pipeline
    overrides = ["experiment=ch4_library", "feasibility=[quasistatic]", "planner=ra", "planner.motion=''",
                 f"plan_library.path={twenty}"]
    plan, outcome = _plan([*overrides, "planner.dead_end_distance=100"], environment)   # all after a dead end
    assert outcome.status == "success" and plan["stats"]["validation"] == "passed"
    assert outcome.stats["adaptation"]["deferred"] is True and outcome.stats["deferred_tried"] >= 1
    plain, first = _plan([*overrides, "planner.dead_end_distance=0"], environment)
    assert first.status == "success" and plain["stats"]["validation"] == "passed"
    assert first.stats["deferred"] == 0 and first.stats["adaptation"]["deferred"] is False
