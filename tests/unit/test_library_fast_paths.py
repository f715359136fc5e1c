"""The library's fast paths give what the plain ones give: ``.npy`` blobs, stacked quaternions."""
from __future__ import annotations

import io
import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from clamber_library.distance import SequenceStack, hausdorff_to_many
from clamber_library.sequence import ContactSequence
from clamber_library.store import _array, _blob


@pytest.mark.parametrize("array", [np.arange(12.0).reshape(4, 3), np.eye(3)[None].repeat(5, axis=0),
                                   np.arange(7), np.zeros((0, 3)), np.asfortranarray(np.arange(12.0).reshape(3, 4)),
                                   np.array(2.5), np.array([True, False])])
def test_npy_blobs_read_as_numpy_loads_them(array: np.ndarray) -> None:
    blob = _blob(array)
    got, expected = _array(blob), np.load(io.BytesIO(blob), allow_pickle=False)
    assert got.dtype == expected.dtype and got.shape == expected.shape and np.array_equal(got, expected)
    assert got.flags.writeable
    with pytest.raises(ValueError):
        _array(blob[:-1] if array.size else blob[:8])   # truncated: numpy's own error


def _sequence(rng: np.random.Generator, n: int) -> ContactSequence:
    angles = rng.uniform(-np.pi, np.pi, n)
    c, s = np.cos(angles), np.sin(angles)
    rotations = np.zeros((n, 3, 3))
    rotations[:, 0, 0], rotations[:, 0, 1], rotations[:, 1, 0], rotations[:, 1, 1] = c, -s, s, c
    rotations[:, 2, 2] = 1.0
    effectors = np.arange(n) % 2
    return ContactSequence(rng.normal(size=(n, 3)), rotations, effectors, ((0, 1), *((k,) for k in range(2, n))),
                           (0, 1), (n - 2, n - 1), 1.0, np.full(n, -1))


def test_stack_appended_after_a_query_converts_the_new_quaternions() -> None:
    rng = np.random.default_rng(5)
    sequences = [_sequence(rng, int(rng.integers(3, 9))) for _ in range(9)]
    query = _sequence(rng, 6)
    stack = SequenceStack(sequences[:4])
    assert np.array_equal(stack.distances(query), hausdorff_to_many(query, sequences[:4]))
    for k, sequence in enumerate(sequences[4:]):
        if k % 2:
            assert sequence.quaternions.shape == (len(sequence), 4)   # converted: stacked at once, between pending ones
        stack.append(sequence)
    assert np.array_equal(stack.distances(query), hausdorff_to_many(query, sequences))


def _contacts(transitions: list) -> list[tuple]:  # type: ignore[type-arg]
    """Each transition's action and child contacts, bit for bit."""
    return [(t.action.end_effector, t.action.type, *((ee, c.surface, c.position.tobytes(), c.rotation.tobytes())
                                                    for ee, c in t.child.stance.contacts.items())) for t in transitions]


def test_repairs_sharing_a_step_cache_find_the_plans_of_uncached_ones(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The first candidates of test environment 100002 (the tests' fixed 20-plan library
    ``data/library_20_quasistatic.sqlite``, the quasi-static pipeline), adapted
    and repaired with one :class:`StepCache` for all: every repair gives the transitions, bit for bit, that a
    repair with a cache of its own gives; the cache serves some expansions and verdicts; a repaired plan's
    transitions all pass the checkers afresh and the plan reaches the goal."""
    from collections import Counter

    from clamber.app.cli import compose
    from clamber.app.compose import build_planner, load_env, robot_of
    from clamber_library.adaptation import adapt
    from clamber_library.projection import project_sequence
    from clamber_library.regions import contact_regions
    from clamber_library.repair import StepCache, feasible, repair
    from clamber_library.sequence import world_sequence

    library = tmp_path / "twenty.sqlite"
    shutil.copyfile(Path(__file__).parent / "data" / "library_20_quasistatic.sqlite", library)
    cfg, registry = compose(["experiment=ch4_library", "feasibility=[quasistatic]", "planner=ra", "planner.motion=''",
                             "seed=100002", f"plan_library.path={library}", "plot=null", "progress=false"])
    environment, robot = load_env(str(cfg.env), int(cfg.seed)), robot_of(cfg)
    planner = build_planner(cfg, registry, environment, robot)
    pipeline, regions = planner.pipeline, contact_regions(environment, robot)
    shared, repaired = StepCache(), 0
    adaptations = []
    for retrieved in planner.library.candidates(environment)[:3]:
        sequence = world_sequence(retrieved.plan.stances)
        adaptations += [adapt(sequence, regions, environment), project_sequence(sequence, environment, robot)]
    for adapted in filter(None, adaptations):
        args = (adapted[0], adapted[1], environment, robot, pipeline.transition, pipeline.checkers, 0.15)
        alone = repair(*args, Counter())
        together = repair(*args, Counter(), cache=shared)
        assert (alone is None) == (together is None)
        if alone is not None and together is not None:
            repaired += 1
            assert alone[1] == together[1] and _contacts(alone[0]) == _contacts(together[0])
            assert feasible(list(together[0]), pipeline.checkers, Counter()) == list(together[0])
            assert environment.reached_goal(together[0][-1].child.stance)
    assert shared.hits > 0
    assert repaired >= 1


def test_a_state_carrying_values_is_never_served_from_the_step_cache() -> None:
    """An exact stance expanded twice is served from the cache; the same stance with a value attached (what a
    checker may read) is expanded afresh."""
    from clamber.builtin.transition import ContactProjection
    from clamber.interfaces import PlanningContext
    from clamber.model.extensions import StateExtension
    from clamber.model.robot import load_robot
    from clamber.model.types import State
    from clamber.scenes import load_scene
    from clamber_library.repair import StepCache

    environment = load_scene("random_surfaces", 100004)
    transition = ContactProjection(ContactProjection.Config(), PlanningContext(environment, load_robot("talos")))
    cache = StepCache()
    first = cache.steps(State(environment.start), transition)
    assert cache.steps(State(environment.start), transition) is first and cache.hits == 1
    mark = StateExtension("step_cache_test_mark", float, "a test value", in_key=False)
    marked = State(environment.start, None, {mark: 1.0})
    again = cache.steps(marked, transition)
    assert again is not first and [t.child.stance.key() for t in again] == [t.child.stance.key() for t in first]
    assert cache.hits == 1
    assert cache.feasible(list(again[:3]), [], Counter()) == list(again[:3]) and cache.hits == 1

