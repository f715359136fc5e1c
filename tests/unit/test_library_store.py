"""The SQLite plan library (clamber_library.store / .library / .commands): round trip, Alg. 2, concurrency,
a killed writer, the PlanLibrary contract, and the ``clamber library`` command's bad-input lines."""
from __future__ import annotations

import json
import multiprocessing
import os
import signal
import sqlite3
import time
from pathlib import Path

import numpy as np
import pytest

from clamber.app.cli import main
from clamber.formats.environment import environment_from_document
from clamber.formats.plan_reader import load_plan_document
from clamber.testing import check_plan_library, small_context
from clamber.testing.library import jitter_plan, stepping_problem
from clamber.validate import validate_plan
from clamber_library.library import SqlitePlanLibrary
from clamber_library.planfiles import plan_to_document
from clamber_library.store import PlanStore

FORK = multiprocessing.get_context("fork")


def stepping_plans(count: int, first: int = 0, document: bool = False):
    """``count`` stepping plans of seeds ``first``…; with ``document`` their provenance embeds the environment."""
    plans = []
    for seed in range(first, first + count):
        env, plan = stepping_problem(seed, steps=4 + seed % 4, palm=seed % 5 == 2)
        if document:
            plan = type(plan)(plan.stances, plan.actions, plan.robot,
                              {**plan.provenance, "environment": {"name": env["name"], "document": env}})
        plans.append(plan)
    return plans


def test_plans_round_trip_through_the_file(tmp_path):
    path = tmp_path / "lib.sqlite"
    plans = stepping_plans(4, document=True)
    store = PlanStore(path, robot="talos", create=True)
    ids = [store.add(p, d_min=0.0) for p in plans]
    store.close()
    store = PlanStore(path, robot="talos")
    assert store.ids == ids and len(store) == 4
    for plan_id, original in zip(ids, plans):
        plan, transform = store.plan(plan_id)
        assert plan.actions == original.actions
        for a, b in zip(plan.stances, original.stances):
            assert a.end_effectors == b.end_effectors
            assert all(np.allclose(a[e].position, b[e].position) and a[e].surface == b[e].surface
                       for e in a.end_effectors)
        assert plan.provenance["seed"] == original.provenance["seed"]
        assert "document" not in plan.provenance["environment"]
        document = store.environment_document(plan.provenance["environment"]["sha256"])
        assert document == original.provenance["environment"]["document"]
        assert np.allclose(transform[:3, 3], original.stances[0].feet_midpoint)
    assert store.connection.execute("SELECT COUNT(*) FROM environments").fetchone()[0] == 4
    assert store.connection.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_exported_plans_pass_the_independent_validator(tmp_path, capsys):
    examples = Path(__file__).resolve().parents[2] / "docs" / "examples" / "formats"
    library = tmp_path / "lib.sqlite"
    assert main(["library", "build", f"out={library}", f"plans='{examples}/[wp]*.plan.json'"]) == 0
    assert "2 novel added" in capsys.readouterr().err  # walk_flat and palm_on_wall
    assert main(["library", "export", str(library), f"out={tmp_path / 'plans'}"]) == 0
    files = sorted((tmp_path / "plans").glob("plan_*.json"))
    assert len(files) == 2
    originals = sorted(json.loads(p.read_text())["stances"].__len__() for p in examples.glob("[wp]*.plan.json"))
    assert sorted(len(json.loads(f.read_text())["stances"]) for f in files) == originals
    for file in files:
        report = validate_plan(load_plan_document(file), source=str(file))
        assert report.ok, [str(v) for v in report.violations]


def test_novelty_rule_on_add(tmp_path):
    store = PlanStore(tmp_path / "lib.sqlite", robot="talos", create=True)
    plan = stepping_plans(1, first=3)[0]
    assert store.add(plan) == 1
    assert store.add(jitter_plan(plan, 0.01)) is None  # < d_min = 0.1
    assert store.add(plan) is None
    assert store.add(jitter_plan(plan, 0.3)) == 2
    assert len(store) == 2


def test_plan_library_contract_holds_and_catches_a_library_that_adds_everything(tmp_path):
    context = small_context()
    made = iter(range(100))

    def factory(d_min: float = 0.1) -> SqlitePlanLibrary:
        path = tmp_path / f"library_{next(made)}.sqlite"
        return SqlitePlanLibrary(SqlitePlanLibrary.Config(path=str(path), d_min=d_min), context)

    check_plan_library(factory, environment_from_document)
    with pytest.raises(AssertionError, match="Alg. 2 rejects it"):
        check_plan_library(lambda: factory(d_min=0.0), environment_from_document)


def _add_all(path: str, first: int, count: int, d_min: float) -> None:
    store = PlanStore(path, robot="talos", create=True)
    for plan in stepping_plans(count, first):
        store.add(plan, d_min)
    store.close()


def test_two_processes_adding_at_once_lose_no_plan(tmp_path):
    path = str(tmp_path / "lib.sqlite")
    workers = [FORK.Process(target=_add_all, args=(path, first, 20, 0.0)) for first in (0, 20)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(60)
        assert worker.exitcode == 0
    store = PlanStore(path, robot="talos")
    assert len(store) == 40
    seeds = sorted(store.plan(i)[0].provenance["seed"] for i in store.ids)
    assert seeds == list(range(40))


def test_two_processes_adding_the_same_plans_store_each_once(tmp_path):
    # both add the same 12 mutually novel plans: each add re-reads the other's commits before its test
    path = str(tmp_path / "lib.sqlite")
    reference = PlanStore(tmp_path / "reference.sqlite", robot="talos", create=True)
    novel = [p.provenance["seed"] for p in stepping_plans(24) if reference.add(p) is not None][:12]
    assert len(novel) == 12
    workers = [FORK.Process(target=_add_seeds, args=(path, novel)) for _ in range(2)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(60)
        assert worker.exitcode == 0
    store = PlanStore(path, robot="talos")
    assert sorted(store.plan(i)[0].provenance["seed"] for i in store.ids) == sorted(novel)


def _add_seeds(path: str, seeds: list[int]) -> None:
    store = PlanStore(path, robot="talos", create=True)
    for seed in seeds:
        store.add(stepping_plans(1, seed)[0])
    store.close()


def _add_forever(path: str, committed) -> None:  # type: ignore[no-untyped-def]
    store = PlanStore(path, robot="talos", create=True)
    seed = 0
    while True:
        plan_id = store.add(stepping_plans(1, seed % 50)[0], d_min=0.0)
        committed.put(plan_id)
        seed += 1


def test_a_killed_writer_leaves_a_readable_library_with_every_committed_plan(tmp_path):
    path = str(tmp_path / "lib.sqlite")
    committed = FORK.Queue()
    writer = FORK.Process(target=_add_forever, args=(path, committed))
    writer.start()
    ids = [committed.get(timeout=30) for _ in range(15)]
    os.kill(writer.pid, signal.SIGKILL)
    writer.join(10)
    assert writer.exitcode == -signal.SIGKILL
    while not committed.empty():
        ids.append(committed.get(timeout=1))
    store = PlanStore(path, robot="talos")
    assert set(ids) <= set(store.ids)
    for plan_id in store.ids:
        plan, _ = store.plan(plan_id)
        assert len(plan.stances) >= 5
    assert store.connection.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    assert store.add(stepping_plans(1, 99)[0], d_min=0.0) == max(store.ids)


def _error_line(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("clamber: error: "), captured.err
    assert "Traceback" not in captured.err
    return lines[0]


def test_bad_library_files_are_one_line_and_exit_2(tmp_path, capsys):
    corrupt = tmp_path / "corrupt.sqlite"
    corrupt.write_bytes(b"SQLite format 3\x00" + os.urandom(3000))
    assert str(corrupt) in _error_line(capsys, ["library", "info", str(corrupt)])
    text = tmp_path / "text.sqlite"
    text.write_text("not a database at all\n" * 100)
    assert "not a readable plan library" in _error_line(capsys, ["library", "info", str(text)])
    other = tmp_path / "other.sqlite"
    sqlite3.connect(other).execute("CREATE TABLE things (x)").connection.commit()
    assert "not a clamber plan library" in _error_line(capsys, ["library", "cluster", str(other)])
    foreign = tmp_path / "foreign.sqlite"
    PlanStore(foreign, robot="atlas", create=True).close()
    plan = stepping_plans(1, document=True)[0]
    plan_file = tmp_path / "plan.json"
    environment = plan.provenance["environment"]["document"]
    plan_file.write_text(json.dumps(plan_to_document(plan, {"name": "talos"}, environment)))
    line = _error_line(capsys, ["library", "add", str(foreign), str(plan_file)])
    assert str(foreign) in line and "'talos'" in line and "'atlas'" in line
    newer = tmp_path / "newer.sqlite"
    PlanStore(newer, robot="talos", create=True).close()
    connection = sqlite3.connect(newer)
    connection.execute("UPDATE meta SET value = 'clamber.library/7' WHERE key = 'format'")
    connection.commit()
    connection.close()
    assert "newer" in _error_line(capsys, ["library", "info", str(newer)])
    assert "no such library file" in _error_line(capsys, ["library", "info", str(tmp_path / "nothing.sqlite")])
    assert "expected one of" in _error_line(capsys, ["library", "grow"])


def test_foreign_robot_library_is_refused_by_plan_library_sqlite(tmp_path):
    foreign = tmp_path / "foreign.sqlite"
    PlanStore(foreign, robot="atlas", create=True).close()
    library = SqlitePlanLibrary(SqlitePlanLibrary.Config(path=str(foreign)), small_context())
    with pytest.raises(Exception) as error:
        len(library)
    assert type(error.value).__name__ == "InputError"
    assert str(foreign) in str(error.value) and "'atlas'" in str(error.value) and "'talos'" in str(error.value)


def test_build_info_and_add_commands(tmp_path, capsys):
    plans = tmp_path / "plans"
    plans.mkdir()
    robot = {"name": "talos"}
    for plan in stepping_plans(5, document=True):
        env = plan.provenance["environment"]["document"]
        document = plan_to_document(plan, robot, env)
        (plans / f"{plan.provenance['seed']}.json").write_text(json.dumps(document))
    failed = {**document, "status": "no_plan"}
    (plans / "failed.json").write_text(json.dumps(failed))
    library = tmp_path / "lib.sqlite"
    assert main(["library", "build", f"out={library}", f"plans={plans}"]) == 0
    assert "5 plans read (1 not success skipped), 5 novel added" in capsys.readouterr().err
    assert main(["library", "info", str(library)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["plans"] == 5 and info["robot"] == "talos" and info["environments"] == 5
    assert sum(info["cluster_sizes"]) == 5 and info["largest_diameter"] <= 0.5
    assert main(["library", "add", str(library), str(plans / "0.json")]) == 0
    assert "0 of 1 plans novel" in capsys.readouterr().err
    assert "status is 'no_plan'" in _error_line(capsys, ["library", "add", str(library), str(plans / "failed.json")])
    assert main(["library", "cluster", str(library), "method=kmeans"]) == 0
    assert "(kmeans," in capsys.readouterr().err
    store = PlanStore(library)
    assert store.meta["robot"] == "talos" and len(store) == 5
    assert time.time() - float(store.meta["created"]) < 600


def test_read_only_store_writes_nothing(tmp_path):
    path = tmp_path / "lib.sqlite"
    store = PlanStore(path, robot="talos", create=True)
    for plan in stepping_plans(3):
        store.add(plan, d_min=0.0)
    store.close()
    before = path.read_bytes()
    reader = PlanStore(path, robot="talos", read_only=True)
    assert len(reader) == 3
    assert sum(len(c.members) for c in reader.clusters("kmeans")) == 3
    with pytest.raises(Exception, match="read-only") as error:
        reader.add(stepping_plans(1, 10)[0])
    assert type(error.value).__name__ == "InputError"
    reader.close()
    assert path.read_bytes() == before
    assert not (tmp_path / "lib.sqlite-wal").exists() or (tmp_path / "lib.sqlite-wal").stat().st_size == 0


def test_limit_uses_the_first_plans_only(tmp_path):
    problems = [stepping_problem(seed, steps=4 + seed % 4, palm=seed % 5 == 2) for seed in range(8)]
    config = SqlitePlanLibrary.Config(path=str(tmp_path / "lib.sqlite"), d_min=0.0, limit=3)
    library = SqlitePlanLibrary(config, small_context())
    ids = library.add([plan for _, plan in problems])
    assert ids == list(range(1, 9)) and len(library) == 3
    assert sorted(m for c in library.clusters() for m in c.members) == [1, 2, 3]
    inside = library.candidates(environment_from_document(problems[1][0]))
    assert inside[0].plan_id == 2 and {c.plan_id for c in inside} <= {1, 2, 3}
    outside = library.candidates(environment_from_document(problems[6][0]))
    assert 7 not in {c.plan_id for c in outside}
    full = SqlitePlanLibrary(SqlitePlanLibrary.Config(path=config.path), small_context())
    assert len(full) == 8 and full.candidates(environment_from_document(problems[6][0]))[0].plan_id == 7


def test_the_stepping_plans_the_tests_store_pass_the_independent_validator():
    from clamber.model.robot import load_robot

    robot = load_robot("talos").to_document()
    for seed in (0, 2, 5, 7):
        environment, plan = stepping_problem(seed, steps=4 + seed % 4, palm=seed % 5 == 2)
        report = validate_plan(plan_to_document(plan, robot, environment), source=f"stepping_{seed}")
        assert report.ok, [str(v) for v in report.violations]


def test_build_never_turns_another_sqlite_file_into_a_library(tmp_path, capsys):
    other = tmp_path / "other.sqlite"
    connection = sqlite3.connect(other)
    connection.execute("CREATE TABLE things (x)")
    connection.commit()
    connection.close()
    plans = tmp_path / "plans"
    plans.mkdir()
    plan = stepping_plans(1, document=True)[0]
    (plans / "a.json").write_text(json.dumps(plan_to_document(plan, {"name": "talos"},
                                                              plan.provenance["environment"]["document"])))
    assert "not a clamber plan library" in _error_line(capsys, ["library", "build", f"out={other}",
                                                                f"plans={plans}"])
    tables = {row[0] for row in sqlite3.connect(other).execute("SELECT name FROM sqlite_master")}
    assert tables == {"things"}
