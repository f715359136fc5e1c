"""``clamber datagen library kinematics=true``: the library's PFS checks every transition by whole-body IK.

The shipped library is built with it, so that its plans are the ones RA's pipeline (quasi-static +
kinematics, §4.5.3) admits; ``kinematics=false`` (the declared default) is the quasi-static preset the
older data folders were made with.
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
