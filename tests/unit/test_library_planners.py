"""planner=ra (Alg. 3) and planner=pfs_ra (PFS ∥ RA, §4.3) with the shipped Talos library and small ones.

RA must solve a perturbed copy (surfaces moved 5 cm and tilted 5°) of the environment of one of the
shipped library's plans (random_surfaces seed 2) and exhaust a one-plan library on an environment its
plan cannot fit; the race must return a valid plan, leave no child process and grow a library of its
own by the novel PFS plan. The ``library`` data kind keeps the core's data-kind contract.
"""
from __future__ import annotations

import json
import multiprocessing
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from omegaconf import OmegaConf

from clamber.app.cli import compose
from clamber.app.compose import build_planner, robot_of
from clamber.formats.environment import environment_from_document
from clamber.formats.plan import plan_document
from clamber.interfaces import SearchLimits
from clamber.model.types import Environment
from clamber.scenes import load_scene
from clamber.testing import check_dataset_spec
from clamber.validate import validate_plan

from clamber_library.datagen import LIBRARY_DATA, TEST_SEEDS, library_subset
from clamber_library.library import shipped_library
from clamber_library.planner import LIBRARY_EXHAUSTED
from clamber_library.store import PlanStore

SEED = 2
SHIPPED = shipped_library("talos")


def _plan(overrides: list[str], environment: Environment, time_limit: float = 20.0) -> tuple[dict[str, Any], Any]:
    """Compose ``clamber plan`` overrides, plan ``environment``, return (validated document, outcome)."""
    cfg, registry = compose(["plot=null", "progress=false", f"time_limit={time_limit}", *overrides])
    robot = robot_of(cfg)
    outcome = build_planner(cfg, registry, environment, robot).plan(SearchLimits(time_limit=time_limit))
    document = plan_document(outcome, environment, robot, OmegaConf.to_container(cfg, resolve=True))
    report = validate_plan(document, environment, robot)
    document["stats"]["validation"] = "passed" if report.ok else report.summary()
    return document, outcome


@pytest.fixture(scope="module")
def stored() -> tuple[int, dict[str, Any]]:
    """The shipped library's plan of random_surfaces seed 2: its id and its environment document."""
    store = PlanStore(SHIPPED, robot="talos")
    try:
        for plan_id in store.ids:
            plan, _ = store.plan(plan_id)
            if plan.provenance.get("seed") == SEED:
                return plan_id, store.environment_document(plan.provenance["environment"]["sha256"])
    finally:
        store.close()
    raise AssertionError(f"the shipped library has no plan of seed {SEED}")


@pytest.fixture(scope="module")
def one_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A library of the shipped library's first plan alone."""
    path = tmp_path_factory.mktemp("library") / "one.sqlite"
    assert library_subset(SHIPPED, path, 1) == 1
    return path


def perturbed(env: dict[str, Any], shift: float = 0.05, tilt_deg: float = 5.0) -> Environment:
    """The environment with every surface but the start and goal patches moved ``shift`` m and tilted.

    Each surface is rotated by ``tilt_deg`` about a horizontal axis through its centroid and moved
    ``shift`` horizontally, axis and direction drawn from a fixed seed.
    """
    env = json.loads(json.dumps(env))
    goal = np.asarray(env["goal"]["position"][:2])
    rng = np.random.default_rng(0)
    for index, surface in enumerate(env["surfaces"]):
        vertices = np.asarray(surface["vertices"], dtype=float)
        inside_goal = vertices[:, 0].min() <= goal[0] <= vertices[:, 0].max() and surface["kind"] == "ground" \
            and np.ptp(vertices[:, 2]) < 1e-9
        if index == 0 or inside_goal:
            continue
        angle = rng.uniform(0.0, 2.0 * np.pi)
        axis = np.array([np.cos(angle), np.sin(angle), 0.0])
        t = np.radians(tilt_deg)
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        rotation = np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * k @ k
        centre = vertices.mean(axis=0)
        direction = rng.uniform(0.0, 2.0 * np.pi)
        move = shift * np.array([np.cos(direction), np.sin(direction), 0.0])
        surface["vertices"] = ((vertices - centre) @ rotation.T + centre + move).tolist()
    return environment_from_document(env, "perturbed")


def test_the_shipped_library_is_built_from_seeds_disjoint_from_the_test_seeds() -> None:
    manifest = json.loads((SHIPPED.parent / "manifest.json").read_text())
    first, last = manifest["environments"]["seeds"]
    assert last < TEST_SEEDS.start and manifest["counts"]["library_size"] >= 200
    store = PlanStore(SHIPPED, robot="talos")
    assert len(store) == manifest["counts"]["library_size"]
    store.close()


def test_ra_solves_a_perturbed_copy_of_a_library_plans_environment(stored: tuple[int, dict[str, Any]]) -> None:
    _, env = stored
    environment = perturbed(env)
    plan, outcome = _plan(["experiment=ch4_library", "planner=ra", "planner.motion=''"], environment)
    assert outcome.status == "success", (outcome.message, outcome.stats)
    assert plan["stats"]["validation"] == "passed"
    assert outcome.stats["library_size"] == len(PlanStore(SHIPPED, robot="talos"))


def test_ra_with_ces_stops_at_its_time_limit(stored: tuple[int, dict[str, Any]]) -> None:
    """CES takes seconds per candidate; RA hands it the plan's deadline, so a 1 s run ends within one CES
    step of 1 s (before, a started optimisation ran to its end) and, without a plan, says why."""
    _, env = stored
    plan, outcome = _plan(["experiment=ch4_library", "planner=ra", "planner.motion=ces"], perturbed(env),
                          time_limit=1.0)
    assert outcome.stats["planning_time_s"] <= 1.0 + 0.5, outcome.stats["planning_time_s"]
    assert outcome.status in ("success", "timeout"), outcome.message
    if outcome.status == "timeout":
        assert "time limit of 1 s reached" in outcome.message
        assert not any(reason.endswith(":motion") for reason in outcome.stats["failures"]), outcome.stats
    assert plan["stats"]["validation"] == "passed"


def test_ra_whose_last_candidate_is_stopped_by_the_deadline_times_out_not_exhausted(
        stored: tuple[int, dict[str, Any]], tmp_path: Path) -> None:
    """A library of the seed-2 plan alone on the perturbed copy: the plan passes repair, CES (seconds) then
    stops at the 1 s deadline, no verdict on the one candidate, so RA reports the time limit. It claims
    ``library_exhausted`` only where both adaptations got a verdict (CES failing fast, under other load)."""
    plan_id, env = stored
    origin, alone = PlanStore(SHIPPED, robot="talos"), PlanStore(tmp_path / "alone.sqlite", robot="talos", create=True)
    plan, _ = origin.plan(plan_id)
    environment = {**plan.provenance["environment"], "document": env}
    alone.add(type(plan)(plan.stances, plan.actions, plan.robot, {**dict(plan.provenance), "environment": environment},
                         plan.trajectory), 0.0)
    alone.recluster()
    origin.close()
    alone.close()
    document, outcome = _plan(["experiment=ch4_library", "planner=ra", "planner.motion=ces",
                               f"plan_library.path={tmp_path / 'alone.sqlite'}"], perturbed(env), time_limit=1.0)
    assert outcome.stats["candidates"] == 1
    failures = outcome.stats["failures"]
    assert outcome.status in ("success", "timeout", LIBRARY_EXHAUSTED), (outcome.status, outcome.message)
    if outcome.status == "timeout":         # CES was stopped (the usual case: it takes seconds)
        assert "time limit of 1 s reached" in outcome.message
    if outcome.status == LIBRARY_EXHAUSTED:  # only when CES finished with its verdict within the second
        assert not any(reason.endswith(":motion_stopped") for reason in failures), failures
        assert sum(failures.values()) == len(["regions", "projection"]), failures
    assert document["stats"]["validation"] == "passed"


def test_ra_exhausts_the_library_on_a_disjoint_environment(one_plan: Path) -> None:
    environment = load_scene("walk_flat_with_wall", 0)   # goal 1.2 m ahead: no 2-4 m plan fits it
    plan, outcome = _plan(["experiment=ch4_library", "planner=ra", "planner.motion=''",
                           f"plan_library.path={one_plan}"], environment)
    assert outcome.status == LIBRARY_EXHAUSTED
    assert plan["status"] == LIBRARY_EXHAUSTED and plan["stats"]["validation"] == "passed"
    assert outcome.stats["library_size"] == 1


def test_race_returns_a_valid_plan_leaves_no_child_and_grows_its_library(one_plan: Path, tmp_path: Path) -> None:
    grown = tmp_path / "grown.sqlite"
    grown.write_bytes(one_plan.read_bytes())
    environment = load_scene("walk_flat_with_wall", 0)
    before = set(multiprocessing.active_children())  # e.g. joblib's reusable workers left by other tests
    plan, outcome = _plan(["experiment=ch4_library", "planner=pfs_ra", "planner.motion=''",
                           f"plan_library.path={grown}"], environment, time_limit=20.0)
    assert outcome.status == "success" and plan["stats"]["validation"] == "passed"
    assert outcome.stats["winner"] == "pfs" and outcome.stats["race"]["ra_status"] == LIBRARY_EXHAUSTED
    assert outcome.stats["library_added"] == 2
    assert set(multiprocessing.active_children()) <= before  # the race's RA process is gone
    store = PlanStore(grown, robot="talos")
    assert len(store) == 2
    store.close()


def test_the_race_never_writes_the_shipped_library() -> None:
    import hashlib

    digest = hashlib.sha256(SHIPPED.read_bytes()).hexdigest()
    environment = load_scene("walk_flat_with_wall", 0)
    cfg, registry = compose(["plot=null", "progress=false", "planner=pfs_ra", "planner.motion=''"])
    planner = build_planner(cfg, registry, environment, robot_of(cfg))
    pfs = planner.pfs.plan(SearchLimits(time_limit=20.0))
    assert pfs.status == "success"
    assert planner._grow(pfs) == ("not added: the shipped library is read-only "
                                  "(give plan_library.path=FILE to grow one)")
    assert hashlib.sha256(SHIPPED.read_bytes()).hexdigest() == digest


def test_the_library_data_kind_keeps_the_contract() -> None:
    check_dataset_spec(LIBRARY_DATA, size=1, options={"scene": "walk_flat_with_wall", "time_limit": 30.0})


def test_the_experiment_checks_with_kinematics_and_ras_plan_replays_through_a_fresh_pipeline(
        stored: tuple[int, dict[str, Any]]) -> None:
    """``experiment=ch4_library`` checks with PFS's pipeline, quasi-static and kinematics: RA's plan of the
    perturbed copy is one chain of the states the kinematics checker gave a configuration (``kinematics_q``,
    warm start of the next step), and it passes a pipeline built afresh, replayed from the start stance."""
    from clamber.interfaces import PlanningContext
    from clamber.model.types import State, Transition

    _, env = stored
    environment = perturbed(env)
    cfg, registry = compose(["plot=null", "progress=false", "time_limit=20", "experiment=ch4_library", "planner=ra",
                             "planner.motion=''"])
    assert list(cfg.feasibility) == ["quasistatic", "kinematics"]
    robot = robot_of(cfg)
    planner = build_planner(cfg, registry, environment, robot)
    assert [c.config.name for c in planner.pipeline.checkers] == ["quasistatic", "kinematics"]  # cheapest first
    outcome = planner.plan(SearchLimits(time_limit=20.0))
    assert outcome.status == "success", outcome.message
    document = plan_document(outcome, environment, robot, OmegaConf.to_container(cfg, resolve=True))
    assert validate_plan(document, environment, robot).ok
    transitions = [step.transition for step in outcome.steps]
    assert all(earlier.child is later.parent for earlier, later in zip(transitions, transitions[1:]))
    assert all("kinematics_q" in {e.name for e in t.child.values} for t in transitions)
    context = PlanningContext(environment, robot, 0, strategies=registry)
    checkers = [registry.build("feasibility", node, context) for node in cfg.feasibility.values()]
    state = State(environment.start)
    for k, t in enumerate(transitions):
        replayed = Transition(state, t.action, State(t.child.stance, t.action.end_effector))
        assert [checker.reject([replayed])[0] for checker in checkers] == [None, None], k
        state = replayed.child


def test_the_race_hands_its_deepening_options_to_ra_and_checks_their_range() -> None:
    from clamber.errors import InputError

    environment = load_scene("walk_flat_with_wall", 0)
    cfg, registry = compose(["plot=null", "progress=false", "planner=pfs_ra", "planner.motion=''",
                             "planner.deepening=1", "planner.deepening_radius=0.1"])
    ra = build_planner(cfg, registry, environment, robot_of(cfg)).ra
    assert (ra.config.deepening, ra.config.deepening_radius) == (1, 0.1)
    with pytest.raises(InputError, match="^planner.deepening must be ≥ 0, got -1$"):   # checked when composed
        compose(["plot=null", "progress=false", "planner=pfs_ra", "planner.deepening=-1"])
