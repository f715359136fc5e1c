"""The core data driver (clamber.data): sharding, seeding, resume, corrupt shards, manifest, backends, CLI."""
from __future__ import annotations

import dataclasses
import json
import os
import signal
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from clamber.app.arguments import parse_arguments
from clamber.app.cli import main as cli
from clamber.data import datagen_options, generate, open_dataset, read_shard, shard_path
from clamber.data.backends import slurm_chunks, slurm_executor
from clamber.data.shards import file_sha256
from clamber.data.spec import Shard, ShardTask
from clamber.errors import InputError
from clamber.testing import SUPPORT_POINTS, check_dataset_spec
from clamber.testing.datasets import make_support_points

RAY = Path(sys.executable).with_name("ray")


def run(out: Path, *argv: str) -> dict:
    """``generate`` on the core's test kind with ``argv`` parsed as the command line would."""
    args = parse_arguments([f"out={out}", "workers=1", *argv], datagen_options(SUPPORT_POINTS), "datagen test")
    return generate(SUPPORT_POINTS, args.options)


def arrays(out: Path, index: int) -> dict[str, np.ndarray]:
    return read_shard(shard_path(out, index), SUPPORT_POINTS)[0]


def same_arrays(a: Path, b: Path, shards: int, spec=SUPPORT_POINTS) -> bool:
    for i in range(shards):
        x, y = read_shard(shard_path(a, i), spec)[0], read_shard(shard_path(b, i), spec)[0]
        if x.keys() != y.keys() or not all(np.array_equal(x[k], y[k], equal_nan=True) for k in x):
            return False
    return True


def test_the_core_test_kind_keeps_the_data_contract() -> None:
    check_dataset_spec(SUPPORT_POINTS, size=5)


def test_shards_split_n_evenly_and_depend_only_on_seed_and_index(tmp_path) -> None:
    run(tmp_path / "a", "n=10", "shards=3", "seed=4")
    assert [len(arrays(tmp_path / "a", i)["inside"]) for i in range(3)] == [4, 3, 3]
    run(tmp_path / "b", "n=10", "shards=3", "seed=4", "range=2:3")        # shard 2 alone, another folder
    assert np.array_equal(arrays(tmp_path / "a", 2)["points"], arrays(tmp_path / "b", 2)["points"])
    expected = ShardTask("support_points", 2, 4, 3, {"half_width": 0.5}).rng().uniform(-1.0, 1.0, size=(3, 2))
    assert np.array_equal(arrays(tmp_path / "a", 2)["points"], expected)  # SeedSequence([seed, index])
    run(tmp_path / "c", "n=10", "shards=3", "seed=5")
    assert not np.array_equal(arrays(tmp_path / "a", 0)["points"], arrays(tmp_path / "c", 0)["points"])
    assert not np.array_equal(arrays(tmp_path / "a", 0)["points"][:3], arrays(tmp_path / "a", 1)["points"])


def test_resume_makes_only_the_missing_shards(tmp_path, capsys) -> None:
    out = tmp_path / "d"
    first = run(out, "n=9", "shards=3", "range=0:2")
    assert sorted(first["shards_made"]) == ["0", "1"] and first["complete"] is False
    stamp = shard_path(out, 0).stat().st_mtime_ns
    capsys.readouterr()
    second = run(out, "n=9", "shards=3")
    err = capsys.readouterr().err
    assert "1 of 3 shards to make" in err and "shard 2 done (1/1)" in err
    assert shard_path(out, 0).stat().st_mtime_ns == stamp and second["complete"] is True
    assert "0 of 3 shards to make" in (run(out, "n=9", "shards=3"), capsys.readouterr().err)[1]


def fixed_square(task: ShardTask) -> Shard:
    """The test kind as it was before it gained ``half_width``: the square of half-width 0.5."""
    return make_support_points(dataclasses.replace(task, options={"half_width": 0.5}))


def test_a_kind_that_gains_an_option_resumes_and_reads_its_old_folders(tmp_path, capsys) -> None:
    out = tmp_path / "old"
    older = dataclasses.replace(SUPPORT_POINTS, options={}, make_shard=fixed_square)  # before half_width existed
    older_run = parse_arguments([f"out={out}", "workers=1", "n=9", "shards=3", "range=0:2"],
                                datagen_options(older), "datagen test")
    generate(older, older_run.options)
    assert "options" in json.loads((out / "manifest.json").read_text()) and \
        read_shard(shard_path(out, 0), older)[1]["options"] == {}
    stamp = shard_path(out, 0).stat().st_mtime_ns
    capsys.readouterr()
    resumed = run(out, "n=9", "shards=3")                                 # default half_width=0.5: the same data
    assert "1 of 3 shards to make" in capsys.readouterr().err and resumed["complete"] is True
    assert shard_path(out, 0).stat().st_mtime_ns == stamp
    assert {read_shard(shard_path(out, i), SUPPORT_POINTS)[1]["options"]["half_width"] for i in range(3)} == {0.5}
    assert len(list(open_dataset(out, SUPPORT_POINTS))) == 3              # one set of options across old and new
    with pytest.raises(InputError, match=r"made with other settings \(options\)"):
        run(out, "n=9", "shards=3", "half_width=0.25")                    # a non-default value is other data


def _truncate(path: Path) -> str:
    path.write_bytes(path.read_bytes()[:60])
    return "unreadable"


def _garbage(path: Path) -> str:
    path.write_bytes(b"not a zip file")
    return "unreadable"


def _other_seed(path: Path) -> str:
    run(path.parent.parent / "other", "n=9", "shards=3", "seed=99")
    path.write_bytes(shard_path(path.parent.parent / "other", 0).read_bytes())
    return "seed is 99, expected 0"


def _missing_array(path: Path) -> str:
    with np.load(path) as data:
        kept = {k: data[k] for k in data.files if k != "inside"}
    np.savez_compressed(path, **kept)
    return "missing or of the wrong shape"


def _rewritten(path: Path) -> str:
    with np.load(path) as data:
        kept = {k: data[k] for k in data.files}
    kept["points"] = kept["points"] + 1e-12            # still a valid shard, but not the one recorded
    np.savez(path, **kept)
    return "SHA-256 differs from the manifest's"


@pytest.mark.parametrize("damage", [_truncate, _garbage, _other_seed, _missing_array, _rewritten])
def test_a_corrupt_shard_is_reported_and_made_again(tmp_path, capsys, damage) -> None:
    out = tmp_path / "data"
    run(out, "n=9", "shards=3")
    before = arrays(out, 0)
    reason = damage(shard_path(out, 0))
    capsys.readouterr()
    manifest = run(out, "n=9", "shards=3")
    err = capsys.readouterr().err
    assert "corrupt shard, made again" in err and reason in err and "1 of 3 shards to make" in err
    after = arrays(out, 0)
    assert all(np.array_equal(before[k], after[k]) for k in before)
    assert manifest["shards_made"]["0"]["sha256"] == file_sha256(shard_path(out, 0))


def test_the_manifest_records_the_run(tmp_path) -> None:
    out = tmp_path / "m"
    run(out, "n=7", "shards=2", "seed=3", "half_width=0.25")
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["manifest"] == "clamber.data-manifest/1" and manifest["kind"] == "support_points"
    assert manifest["format"] == "clamber.support-points/1" and manifest["complete"] is True
    assert (manifest["n"], manifest["shards"], manifest["seed"]) == (7, 2, 3)
    assert manifest["options"] == {"half_width": 0.25} and manifest["backend"] == "joblib"
    assert {"python", "numpy", "clamber", "joblib"} <= set(manifest["versions"])
    for index, size in ((0, 4), (1, 3)):
        entry = manifest["shards_made"][str(index)]
        path = shard_path(out, index)
        assert entry["file"] == path.name and entry["size"] == size and entry["bytes"] == path.stat().st_size
        assert entry["sha256"] == file_sha256(path) and entry["seconds"] >= 0 and entry["backend"] == "joblib"
    from clamber.errors import InputError

    with pytest.raises(InputError, match=r"other settings \(options\)"):
        run(out, "n=7", "shards=2", "seed=3", "half_width=0.3")


def test_unknown_kinds_and_bad_options_are_one_line(capsys) -> None:
    # the available kinds are every installed plugin's (dynamics, library, traversability, …), in order
    for argv, message in ((["datagen", "nosuchkind"], "datagen: unknown kind 'nosuchkind'; available: "),
                          (["train", "nosuchkind"], "train: unknown kind 'nosuchkind'; available: "),
                          (["datagen", "dynamics", "backend=spark"], "backend must be one of"),
                          (["datagen", "dynamics", "n=0"], "datagen dynamics: n must be > 0, got 0"),
                          (["datagen", "dynamics", "n=4", "shards=5"], "need shards <= n")):
        assert cli(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("clamber: error: ") and message in err[0], (argv, err)


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_ray_with_an_unreachable_address_is_exit_2_in_one_line(tmp_path, capsys) -> None:
    started = time.perf_counter()
    code = cli(["datagen", "dynamics", "n=4", "shards=2", f"out={tmp_path / 'r'}", "backend=ray",
                f"address=127.0.0.1:{_free_port()}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no Ray cluster reachable at address='127.0.0.1:" in err[0]
    assert time.perf_counter() - started < 10 and not list((tmp_path / "r").glob("shard_*"))


def test_a_missing_extra_names_it(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)          # as if `clamber[ray]` were not installed
    monkeypatch.setitem(sys.modules, "submitit", None)
    for backend, extra in (("ray", "clamber[ray]"), ("slurm", "clamber[slurm]")):
        assert cli(["datagen", "dynamics", "n=4", "shards=2", f"out={tmp_path / backend}", f"backend={backend}"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"pip install '{extra}'" in err[0]


@pytest.fixture()
def login_node(tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    """A PATH with an ``srun`` that fails if run (submitit only looks for it); no ``sbatch``: nothing is submitted."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    srun = bin_dir / "srun"
    srun.write_text("#!/bin/sh\necho 'srun must not run in this test' >&2\nexit 1\n")
    srun.chmod(srun.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    return tmp_path


def test_the_slurm_job_is_built_without_submitting(login_node, capsys) -> None:
    out = login_node / "s"
    code = cli(["datagen", "dynamics", "n=10", "shards=5", f"out={out}", "backend=slurm", "partition=short",
                "time_min=30", "cpus_per_task=2", "mem_gb=4", "jobs=3", "dry_run=true"])
    captured = capsys.readouterr()
    assert code == 0 and "5 of 5 shards to make" in captured.err
    script = captured.out
    for line in ("#SBATCH --partition=short", "#SBATCH --time=30", "#SBATCH --cpus-per-task=2",
                 "#SBATCH --mem=4096MB", "#SBATCH --array=0-2%3", "#SBATCH --job-name=clamber-datagen-dynamics",
                 f"{sys.executable} -u -m submitit.core._submit"):
        assert line in script, line
    assert not list(out.glob("shard_*")) and not (out / "manifest.json").exists()
    executor = slurm_executor(out, "dynamics", {"time_min": 5, "cpus_per_task": 2, "jobs": 3, "partition": None})
    assert executor.parameters == {"job_name": "clamber-datagen-dynamics", "time": 5, "cpus_per_task": 2,
                                   "array_parallelism": 3}
    tasks = [ShardTask("dynamics", i, 0, 2, {}) for i in range(5)]
    assert [[t.index for t in chunk] for chunk in slurm_chunks(tasks, 2)] == [[0, 1], [2, 3], [4]]


def test_slurm_without_srun_is_one_line(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    assert cli(["datagen", "dynamics", "n=4", "shards=2", f"out={tmp_path / 's'}", "backend=slurm"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "backend=slurm" in err[0] and "srun" in err[0]


# --- Ray: a real local cluster, started the way a user starts one ---------------------------------


@pytest.fixture(scope="module")
def ray_cluster(tmp_path_factory):  # type: ignore[no-untyped-def]
    """``ray get-auth-token --generate`` then ``ray start --head`` (2 CPUs) in a private HOME; stopped after."""
    home = tmp_path_factory.mktemp("ray-home")
    port = _free_port()
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("HOME", str(home))
        patch.setenv("RAY_USAGE_STATS_ENABLED", "0")
        patch.delenv("RAY_ADDRESS", raising=False)
        subprocess.run([str(RAY), "get-auth-token", "--generate"], check=True, capture_output=True, timeout=60)
        head = subprocess.Popen([str(RAY), "start", "--head", "--block", f"--port={port}", "--num-cpus=2",
                                 "--include-dashboard=false", "--disable-usage-stats",
                                 f"--temp-dir={home / 'ray'}"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                    break
                except OSError:
                    assert head.poll() is None and time.monotonic() < deadline, "ray start --head failed"
                    time.sleep(0.2)
            yield f"127.0.0.1:{port}"
        finally:
            head.send_signal(signal.SIGTERM)                 # `ray start --block` stops its processes
            try:
                head.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(head.pid, signal.SIGKILL)
                head.wait()


def test_ray_makes_the_same_shards_as_joblib_bit_for_bit(ray_cluster, tmp_path, capsys) -> None:
    common = ["datagen", "dynamics", "n=8", "shards=4", "seed=11"]
    names = []
    for name, extra in (("joblib", ["workers=2"]), ("ray", ["backend=ray", f"address={ray_cluster}"]),
                        ("ray_local", ["backend=ray", "workers=2"])):
        assert cli([*common, f"out={tmp_path / name}", *extra]) == 0, capsys.readouterr().err
        names.append(name)
    err = capsys.readouterr().err
    assert err.count("backend ray") == 2 and "shard 3 done" in err
    from clamber_dynamics.datagen import DYNAMICS_DATA

    assert same_arrays(tmp_path / "joblib", tmp_path / "ray", 4, DYNAMICS_DATA)
    assert same_arrays(tmp_path / "joblib", tmp_path / "ray_local", 4, DYNAMICS_DATA)
    manifests = {name: json.loads((tmp_path / name / "manifest.json").read_text()) for name in names}
    assert manifests["ray"]["backend"] == "ray" and "ray" in manifests["ray"]["versions"]
    assert manifests["joblib"]["shards_made"].keys() == manifests["ray"]["shards_made"].keys() == set("0123")


# --- the dynamics kind end to end ------------------------------------------------------------------


def test_datagen_and_train_dynamics_end_to_end(tmp_path, capsys) -> None:
    data, models = tmp_path / "data", tmp_path / "models"
    assert cli(["datagen", "dynamics", "n=6", "shards=2", f"out={data}", "seed=2", "workers=1"]) == 0
    assert cli(["train", "dynamics", f"data={data}", f"out={models}", "epochs=1", "threads=1"]) == 0
    manifest = json.loads((data / "manifest.json").read_text())
    meta = json.loads((models / "metadata.json").read_text())
    assert manifest["complete"] and manifest["options"] == {"robot": "talos", "sampler": "boundary",
                                                    "split": "train", "guide": ""}
    assert meta["dataset_shards"] == 2 and len(meta["dataset_sha256"]) == 64
    capsys.readouterr()
    assert cli(["train", "dynamics", f"data={data}", f"out={models}", "epochs=0"]) == 2
    assert capsys.readouterr().err.strip() == "clamber: error: train dynamics: epochs must be > 0, got 0"
