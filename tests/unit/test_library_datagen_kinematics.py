"""``clamber datagen library kinematics=true``: the library's PFS checks every transition by whole-body IK.

The shipped library is built with it, so that its plans are the ones RA's pipeline (quasi-static +
kinematics, §4.5.3) admits; ``kinematics=false`` (the declared default) is the quasi-static preset the
older data folders were made with. ``clamber train library`` makes a new library from a data folder
alone and refuses an existing ``out`` file (it used to add the folder's plans to it, so that its
manifest described a library it had not built).
"""
from __future__ import annotations

from clamber.data import ShardTask

from clamber_library.datagen import LIBRARY_DATA, make_shard


def _shard(kinematics: bool) -> dict:
    options = {"robot": "talos", "scene": "walk_flat_with_wall", "first_env": 0, "time_limit": 30.0,
               "kinematics": kinematics}
    shard = make_shard(ShardTask("library", 0, 0, 1, options))
    assert shard.arrays["found"].tolist() == [1]
    (plan,) = shard.meta["plans"]
    return plan["document"]


def test_kinematics_true_plans_with_the_whole_body_ik_check_and_false_without() -> None:
    assert LIBRARY_DATA.options["kinematics"].default is False
    with_ik = _shard(True)
    assert [checker["name"] for checker in with_ik["config"]["feasibility"].values()] == ["quasistatic", "kinematics"]
    assert with_ik["stats"]["validation"] == "passed"
    without = _shard(False)
    assert [checker["name"] for checker in without["config"]["feasibility"].values()] == ["quasistatic"]


def test_train_library_writes_a_new_library_and_refuses_an_existing_file(tmp_path) -> None:
    import subprocess
    import sys

    from clamber_library.store import PlanStore

    clamber = [sys.executable, "-m", "clamber.app.cli"]
    data, out = tmp_path / "data", tmp_path / "lib.sqlite"
    subprocess.run([*clamber, "datagen", "library", "n=1", "scene=walk_flat_with_wall", "time_limit=30",
                    "workers=1", f"out={data}"], check=True, capture_output=True)
    first = subprocess.run([*clamber, "train", "library", f"data={data}", f"out={out}"], capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    again = subprocess.run([*clamber, "train", "library", f"data={data}", f"out={out}"], capture_output=True, text=True)
    assert again.returncode == 2
    assert again.stderr.strip().splitlines() == [
        f"clamber: error: train library: out={out} exists; train writes a new library from the data alone "
        "(remove the file, or add plans to it with clamber library add)"]
    store = PlanStore(out, robot="talos")
    assert len(store) == 1
    store.close()
