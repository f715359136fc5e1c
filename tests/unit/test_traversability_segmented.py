"""``planner=segmented`` (Ch. V §5.6–5.9, Alg. 6): one continuous valid plan, its segments recorded, RA
before the PFS leading to it, RA failure falling back to PFS, the time limit and an interrupt honoured.

The scene is two_corridor seed 0 with the untrained ``features`` model: its guiding path changes mode twice
(feet, all, feet); ``segmenter.t_tr=0.01`` makes one feet stretch an RA segment (PFS, RA, PFS, PFS) and
``t_tr=0`` every segment RA. Every plan is re-checked by the independent validator.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import pytest
import yaml

from clamber.app.cli import compose
from clamber.app.compose import build_planner, finish_plan, load_env, robot_of
from clamber.errors import InputError
from clamber.interfaces import SearchLimits
from clamber.interfaces.segmenter import CONTACT_MODES
from clamber.scenes import load_scene
from clamber_traversability.segment_run import exploration_order

#: the palms each mode may place
PALMS = {"feet": (), "feet_left_palm": ("left_hand",), "feet_right_palm": ("right_hand",),
         "all": ("left_hand", "right_hand")}
SCENE = ["env=two_corridor", "seed=0", "planner=segmented", "traversability=features", "plot=null", "progress=false"]


def segmented(overrides: list[str], time_limit: float = 60.0,
              on_progress: Callable[[dict[str, Any]], None] | None = None) -> tuple[dict[str, Any], Any]:
    """Plan two_corridor seed 0 with ``overrides``; the plan document and the validator's report."""
    cfg, registry = compose([*SCENE, f"time_limit={time_limit}", *overrides])
    environment, robot = load_scene("two_corridor", 0), robot_of(cfg)
    limits = SearchLimits(time_limit=time_limit, on_progress=on_progress, progress_every=0.0)
    outcome = build_planner(cfg, registry, environment, robot).plan(limits)
    return finish_plan(outcome, cfg, registry, environment, robot)


def check_joined(document: dict[str, Any]) -> list[dict[str, Any]]:
    """The segments of a plan's guiding_path block, checked to tile its stances in path order."""
    block = document["guiding_path"]
    segments = block["segments"]
    poses = block["poses"]
    assert len(block["modes"]) == len(block["traversability"]) == len(poses) - 1
    assert set(block["modes"]) <= set(CONTACT_MODES)
    assert segments[0]["stances"][0] == 0 and segments[0]["start"] == 0
    for before, after in zip(segments, segments[1:]):
        assert after["stances"][0] == before["stances"][1]        # the next segment starts where this ended
        assert after["start"] == before["end"]                     # and at its last guiding path pose
    assert segments[-1]["end"] == len(poses) - 1
    assert segments[-1]["stances"][1] == len(document["stances"]) - 1
    for segment in segments:                                       # each planner kept to its mode's palms
        first, last = segment["stances"]
        placed = {t["end_effector"] for t in document["transitions"][first:last]
                  if t["end_effector"].endswith("hand") and t["type"] != "break"}
        assert placed <= set(PALMS[segment["mode"]]), (segment, placed)
    heat = block["heat_map"]
    assert len(heat["values"]) >= 1 and heat["resolution"] == pytest.approx(0.15)
    return segments


def test_alg6_order_puts_each_ra_segment_before_the_pfs_run_leading_to_it() -> None:
    assert exploration_order(["pfs", "pfs", "ra", "pfs", "ra", "ra", "pfs"]) == [2, 0, 1, 4, 3, 5, 6]
    assert exploration_order(["pfs", "pfs"]) == [0, 1]
    assert exploration_order(["ra"]) == [0]


def test_segmentation_with_pfs_is_one_valid_plan_with_its_segments_recorded() -> None:
    document, report = segmented(["planner.ra_planner=null"])
    assert report.ok, report.summary()
    assert document["status"] == "success"
    segments = check_joined(document)
    assert [s["mode"] for s in segments] == ["feet", "all", "feet"]
    assert all(s["planned_by"] == "pfs" and s["status"] == "success" for s in segments)
    assert document["stats"]["ra"] == "ra_planner: null"


def test_ra_is_planned_before_the_pfs_segment_leading_to_it_and_the_plan_joins() -> None:
    document, report = segmented(["segmenter=eq59", "segmenter.t_tr=0.01"])
    assert report.ok, report.summary()
    assert document["status"] == "success"
    segments = check_joined(document)
    assert [s["method"] for s in segments] == ["pfs", "ra", "pfs", "pfs"]
    assert [s["planned_by"] for s in segments] == ["pfs", "ra", "pfs", "pfs"]
    assert document["stats"]["planned_order"] == ["ra_look_ahead:1", "pfs:0", "ra:1", "pfs:2", "pfs:3"]
    assert document["stats"]["alg6_order"] == [1, 0, 2, 3]
    ra = segments[1]
    assert ra["stances"][1] > ra["stances"][0]          # RA contributed steps of its own


def test_adjacent_ra_segments_are_bridged_by_pfs() -> None:
    document, report = segmented(["segmenter=eq59", "segmenter.t_tr=0"])
    assert report.ok, report.summary()
    segments = check_joined(document)
    by = [s["planned_by"] for s in segments]
    assert by[0] in ("ra", "pfs_fallback")
    for before, after, later in zip(by, by[1:], by[2:]):
        if before == "ra" and later == "ra":          # two RA plans are joined by a PFS bridge between them
            assert after == "pfs_bridge"
    assert "pfs_bridge" in by
    bridge = segments[by.index("pfs_bridge")]
    assert bridge["start"] == bridge["end"] and bridge["mode"] == "all"


def test_ra_failure_falls_back_to_pfs_with_an_empty_plan_library(tmp_path: Path) -> None:
    library = tmp_path / "empty.sqlite"
    document, report = segmented(["segmenter=eq59", "segmenter.t_tr=0",
                                  f"+planner.ra_planner.plan_library={{name: sqlite, path: '{library}'}}"])
    assert report.ok, report.summary()
    assert document["status"] == "success"
    segments = check_joined(document)
    assert [s["method"] for s in segments] == ["ra", "ra", "ra"]
    assert [s["planned_by"] for s in segments] == ["pfs_fallback"] * 3
    failures = document["stats"]["ra_failures"]
    assert [f["status"] for f in failures] == ["library_exhausted"] * 3


def test_with_ra_not_installed_every_segment_is_pfs() -> None:
    document, report = segmented(["plugins.block=[clamber_library]", "segmenter=eq59", "segmenter.t_tr=0"])
    assert report.ok, report.summary()
    assert document["status"] == "success"
    segments = check_joined(document)
    assert [s["planned_by"] for s in segments] == ["pfs_fallback"] * len(segments)
    assert "not installed" in document["stats"]["ra"]


def test_a_time_limit_spent_on_the_guiding_path_times_out_at_the_start() -> None:
    document, report = segmented(["planner.ra_planner=null"], time_limit=0.2)
    assert report.ok, report.summary()
    assert document["status"] == "no_plan"      # as PFS: timeout only for an interrupted run
    assert "time limit of 0.2 s reached" in document["message"]
    assert len(document["stances"]) == 1 and document["transitions"] == []
    # stopped between the guiding path's stages (features, predictions): no segment planner is built
    assert "guiding path's" in document["message"] and document["stats"]["guiding_path"] == "stopped"
    assert document["stats"]["segment_count"] == 0 and "guiding_path" not in document


def test_an_ra_segment_stopped_by_the_time_limit_is_no_plan_as_pfs_reports_it() -> None:
    """Every segment RA, RA given all the time left with CES (seconds a candidate): RA stops at the limit with
    its own ``timeout``; the run was not interrupted, so the plan says ``no_plan`` and the time limit."""
    document, report = segmented(["segmenter=eq59", "segmenter.t_tr=0", "planner.ra_share=1",
                                  "planner.ra_planner.motion=ces"], time_limit=5.0)
    assert report.ok, report.summary()
    assert document["status"] == "no_plan" and "time limit of 5 s reached" in document["message"]
    assert [(s["planned_by"], s["status"]) for s in document["guiding_path"]["segments"]] == [("ra", "timeout")]


def test_an_interrupt_in_the_second_segment_keeps_the_first_segments_stances() -> None:
    seen: list[int] = []
    stop_box: dict[str, Any] = {}

    def progress(report: dict[str, Any]) -> None:
        """Interrupt as soon as a second search starts (its expansion count starts again)."""
        if seen and report["expansions"] < seen[-1]:
            stop_box["limits"].stop.set()
        seen.append(report["expansions"])

    cfg, registry = compose([*SCENE, "time_limit=60", "planner.ra_planner=null"])
    environment, robot = load_scene("two_corridor", 0), robot_of(cfg)
    limits = SearchLimits(time_limit=60.0, on_progress=progress, progress_every=0.0)
    stop_box["limits"] = limits
    outcome = build_planner(cfg, registry, environment, robot).plan(limits)
    document, report = finish_plan(outcome, cfg, registry, environment, robot)
    assert report.ok, report.summary()
    assert document["status"] == "timeout" and "interrupted" in document["message"]
    segments = document["guiding_path"]["segments"]
    assert [s["status"] for s in segments] == ["success", "timeout"]
    assert segments[0]["stances"][1] == len(document["stances"]) - 1 > 0
    assert segments[1]["stances"] == [segments[0]["stances"][1]] * 2


def test_bad_segment_planner_options_are_refused_before_planning() -> None:
    with pytest.raises(InputError, match="planner.pfs_planner.name: unknown planner 'nope'"):
        segmented(["planner.pfs_planner.name=nope"])
    with pytest.raises(InputError, match="ra_share"):
        compose([*SCENE, "planner.ra_share=0"])
    with pytest.raises(InputError, match="planner.ra_planner: planner.bogus: unknown option of planner 'ra'"):
        segmented(["+planner.ra_planner.bogus=1"])


def test_the_default_model_is_svr_only_where_its_regressors_ship() -> None:
    from clamber_traversability.segmented import Segmented
    from clamber_traversability.svr_model import SHIPPED

    shipped = (SHIPPED / "regressors.npz").is_file()
    assert Segmented.component_defaults.get("traversability") == ("svr" if shipped else "features")
    assert Segmented.component_defaults.get("segmenter") == "eq59"


def pad(y0: float, y1: float) -> dict[str, Any]:
    """A 0.4 m long ground pad between ``y0`` and ``y1``."""
    return {"vertices": [[-0.2, y0, 0.0], [0.2, y0, 0.0], [0.2, y1, 0.0], [-0.2, y1, 0.0]], "kind": "ground"}


def test_without_a_guiding_path_the_whole_problem_is_one_pfs_segment(tmp_path: Path) -> None:
    """Feet on two pads 0.5 m apart: no Eq. 5.5 pair (feet 0.18-0.30 m apart) stands there, so the start cell
    is invalid and there is no guiding path; PFS alone then finds no step off the pads either."""
    document = {"format": "clamber.environment/1", "name": "two_pads", "friction": 0.5,
                "surfaces": [pad(0.17, 0.33), pad(-0.33, -0.17),
                             {"vertices": [[1.0, -0.5, 0.0], [2.0, -0.5, 0.0], [2.0, 0.5, 0.0], [1.0, 0.5, 0.0]],
                              "kind": "ground"}],
                "start": {"left_foot": {"position": [0.0, 0.25, 0.0], "quaternion": [0, 0, 0, 1]},
                          "right_foot": {"position": [0.0, -0.25, 0.0], "quaternion": [0, 0, 0, 1]}},
                "goal": {"position": [1.5, 0.0, 0.0], "radius": 0.2}}
    scene = tmp_path / "two_pads.yaml"
    scene.write_text(yaml.safe_dump(document))
    cfg, registry = compose([f"env={scene}", "planner=segmented", "traversability=features", "plot=null",
                             "progress=false"])
    environment, robot = load_env(str(scene)), robot_of(cfg)
    outcome = build_planner(cfg, registry, environment, robot).plan(SearchLimits(time_limit=30.0))
    plan, report = finish_plan(outcome, cfg, registry, environment, robot)
    assert report.ok, report.summary()
    assert plan["status"] == "no_plan" and "search exhausted" in plan["message"]
    block = plan["guiding_path"]
    assert block["poses"] == [] and block["modes"] == [] and block["traversability"] == []
    assert block["segments"] == [{"start": 0, "end": 0, "mode": "all", "method": "pfs",
                                  "planned_by": "pfs_fallback", "stances": [0, 0], "status": "no_plan"}]
    assert plan["stats"]["guiding_path"].startswith("none to the goal")
