"""The plan's ``guiding_path`` block (Ch. V) in ``plot=`` pictures and its reader (clamber.formats.guiding_path)."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from clamber.app.bench_variants import segment_counts
from clamber.app.cli import main
from clamber.app.plot import plan_figure, plot_plan
from clamber.app.plot_guiding_path import MODE_COLOURS
from clamber.errors import InputError
from clamber.formats.environment import environment_from_document
from clamber.formats.guiding_path import read_guiding_path
from clamber.interfaces import CONTACT_MODES, PlanningContext
from clamber.model.robot import load_robot
from clamber.scenes._build import box_top, document, foot_stance, goal, ground, vertical_wall, wall

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "formats" / "palm_on_wall.plan.json"


def _block() -> dict:
    """Five torso cells along the palm_on_wall example: feet, then two edges with the left palm, then feet."""
    return {
        "poses": [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.6, 0.0, 0.0], [0.9, 0.0, 0.0], [1.2, 0.0, 0.0]],
        "modes": ["feet", "feet_left_palm", "feet_left_palm", "feet"],
        "traversability": [0.05, 0.6, 0.7, 0.1],
        "segments": [
            {"start": 0, "end": 1, "mode": "feet", "method": "pfs", "planned_by": "pfs", "stances": [0, 2],
             "status": "success"},
            {"start": 1, "end": 3, "mode": "feet_left_palm", "method": "ra", "planned_by": "pfs_fallback",
             "stances": [2, 5], "status": "success"},
            {"start": 3, "end": 4, "mode": "feet", "method": "pfs", "planned_by": "pfs", "stances": [5, 7],
             "status": "success"},
        ],
        "heat_map": {"origin": [-0.3, -0.6], "resolution": 0.3,
                     "values": [[0.1, 0.2, 0.9, None, 0.5, 0.4, 0.3]] * 4 + [[None] * 7]},
    }


@pytest.fixture(scope="module")
def plan() -> dict:
    document = json.loads(EXAMPLE.read_text())
    document["guiding_path"] = _block()
    return document


@pytest.fixture(scope="module")
def environment(plan):
    return environment_from_document(plan["environment"]["document"])


def _by_gid(figure, gid: str) -> list:
    return [a for a in figure.findobj() if a.get_gid() == gid]


def _edge_colours(collection) -> list[tuple]:
    return [tuple(np.round(c, 3)) for c in collection.get_colors()]


def test_the_path_is_drawn_coloured_by_mode_in_both_views(plan, environment) -> None:
    figure = plan_figure(plan, environment)
    top, ax3 = figure.axes[0], figure.axes[1]
    paths = _by_gid(figure, "guiding_path")
    assert len(paths) == 2 and paths[0] in top.collections and paths[1] in ax3.collections
    expected = [tuple(np.round(to_rgba(MODE_COLOURS[m]), 3)) for m in plan["guiding_path"]["modes"]]
    for collection in paths:
        assert _edge_colours(collection) == expected
    np.testing.assert_allclose(paths[0].get_segments()[1], [[0.3, 0.0], [0.6, 0.0]])


def test_segment_boundaries_are_marked_with_their_method(plan, environment) -> None:
    figure = plan_figure(plan, environment)
    marked = _by_gid(figure, "guiding_path_segments")
    labels = sorted(a.get_text() for a in marked if hasattr(a, "get_text"))
    assert labels == ["0: PFS", "1: RA → PFS fallback", "2: PFS"]
    (markers,) = [a for a in marked if not hasattr(a, "get_text")]
    np.testing.assert_allclose(markers.get_xdata(), [0.0, 0.3, 0.9, 1.2])   # segment starts and the path's end


def test_the_heat_map_lies_under_the_path_with_invalid_cells_left_out(plan, environment) -> None:
    figure = plan_figure(plan, environment)
    (image,) = _by_gid(figure, "guiding_path_heat_map")
    top = figure.axes[0]
    assert image in top.images and image.get_zorder() < _by_gid(figure, "guiding_path")[0].get_zorder()
    data = image.get_array()
    assert data.shape == (5, 7) and int(np.ma.count_masked(data)) == 4 + 7
    np.testing.assert_allclose(image.get_extent(), [-0.45, 1.65, -0.75, 0.75])
    assert len(figure.axes) == 3, "top view, 3-D view and the heat map's colour bar"


def test_the_png_shows_the_mode_colours(plan, environment, tmp_path) -> None:
    from matplotlib.image import imread

    image = imread(str(plot_plan(plan, environment, tmp_path / "guided.png")))[..., :3]
    for mode in ("feet", "feet_left_palm"):
        rgb = np.array(to_rgba(MODE_COLOURS[mode])[:3])
        assert int((np.abs(image - rgb).max(axis=-1) < 0.08).sum()) >= 30, mode
    rgb = np.array(to_rgba(MODE_COLOURS["all"])[:3])
    assert int((np.abs(image - rgb).max(axis=-1) < 0.03).sum()) == 0, "a mode the path does not use is absent"


def test_a_plan_without_the_block_draws_as_before(plan, environment) -> None:
    bare = {k: v for k, v in plan.items() if k != "guiding_path"}
    figure = plan_figure(bare, environment)
    assert len(figure.axes) == 2
    for gid in ("guiding_path", "guiding_path_segments", "guiding_path_heat_map"):
        assert not _by_gid(figure, gid)


BROKEN = [
    (lambda b: b.update(modes=["feet", "walking", "feet_left_palm", "feet"]), "guiding_path.modes[1]"),
    (lambda b: b.update(traversability=[0.1, 0.2]), "guiding_path.traversability has 2 entries"),
    (lambda b: b["poses"].__setitem__(2, [0.6, 0.0]), "guiding_path.poses[2]"),
    (lambda b: b["segments"][1].update(method="rrt"), "guiding_path.segments[1].method"),
    (lambda b: b["segments"][2].update(end=9), "guiding_path.segments[2]"),
    (lambda b: b["segments"][0].update(planned_by="magic"), "guiding_path.segments[0].planned_by"),
    (lambda b: b["heat_map"]["values"].__setitem__(1, [0.1]), "guiding_path.heat_map.values[1]"),
    (lambda b: b["heat_map"].update(resolution=0), "guiding_path.heat_map.resolution"),
    (lambda b: b["heat_map"].update(values=[["hot"]]), "guiding_path.heat_map.values[0][0]"),
    (lambda b: b["segments"][0].update(stances=[0, 10_000]), "guiding_path.segments[0].stances"),
]


@pytest.mark.parametrize("breaks, field", BROKEN)
def test_a_malformed_block_names_its_field(plan, environment, breaks, field) -> None:
    broken = copy.deepcopy(plan)
    breaks(broken["guiding_path"])
    with pytest.raises(InputError, match=field.replace("[", r"\[").replace("]", r"\]")):
        read_guiding_path(broken)
    with pytest.raises(InputError):
        plan_figure(broken, environment)


@pytest.mark.parametrize("command", ["validate", "view"])
def test_a_malformed_block_is_exit_2_with_one_line(plan, tmp_path, capsys, command) -> None:
    broken = copy.deepcopy(plan)
    broken["guiding_path"]["segments"][1]["mode"] = "hands"
    path = tmp_path / "broken.plan.json"
    path.write_text(json.dumps(broken))
    assert main([command, str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("clamber: error:") and "guiding_path.segments[1].mode" in err[0]


def test_a_real_guiding_path_and_its_segments_draw(tmp_path) -> None:
    from clamber_traversability.guiding_path import GuidingPathPlanner, GuidingPathSettings
    from clamber_traversability.models import FeatureTraversability
    from clamber_traversability.segmenter import Eq59Segmenter

    surfaces = [ground(box_top(-0.5, 2.5, -0.8, 0.8)), ground(box_top(4.5, 7.5, -0.8, 0.8)),
                wall(vertical_wall(2.5, 4.5, 0.75, 0.6, 2.2, -1.0))]
    for x in np.arange(2.65, 4.5, 0.3):
        surfaces += [ground(box_top(x - 0.14, x + 0.14, y - 0.14, y + 0.14)) for y in (-0.13, 0.13)]
    scene = document("palm_passage", surfaces, foot_stance(), goal(7.0, 0.0, 0.0))
    context = PlanningContext(environment_from_document(scene), load_robot("talos"), 0)
    planner = GuidingPathPlanner(context.environment, FeatureTraversability(FeatureTraversability.Config(), context),
                                 GuidingPathSettings())
    path = planner.plan((0.0, 0.0, 0.0), (7.0, 0.0))
    segments = Eq59Segmenter(Eq59Segmenter.Config(), context).segment(path)
    nx, ny = planner.grid.shape
    best = planner.cost.min(axis=(1, 2)).reshape(nx, ny, -1).min(axis=2)          # the easiest Δg_tr per cell
    valid = planner.valid.reshape(nx, ny, -1).any(axis=2)
    values = [[float(best[i, j]) if valid[i, j] else None for i in range(nx)] for j in range(ny)]
    block = {"poses": path.poses.tolist(), "modes": [CONTACT_MODES[m] for m in path.modes],
             "traversability": path.traversability.tolist(),
             "segments": [{"start": s.start, "end": s.end, "mode": CONTACT_MODES[s.mode], "method": s.method}
                          for s in segments],
             "heat_map": {"origin": planner.grid.lower.tolist(), "resolution": planner.grid.resolution,
                          "values": values}}
    plan = {"format": "clamber.plan/1", "status": "no_plan", "robot": {"name": "talos"},
            "environment": {"document": scene}, "stances": [], "guiding_path": block}
    figure = plan_figure(plan, context.environment)
    top_path = _by_gid(figure, "guiding_path")[0]
    palm = to_rgba(MODE_COLOURS["feet_left_palm"])
    colours = [tuple(c) for c in top_path.get_colors()]
    assert colours.count(palm) == int(np.sum(path.modes == 1)) > 0
    labels = [a.get_text() for a in _by_gid(figure, "guiding_path_segments") if hasattr(a, "get_text")]
    assert len(labels) == len(segments) >= 3
    (image,) = _by_gid(figure, "guiding_path_heat_map")
    assert image.get_array().shape == (ny, nx) and np.ma.count_masked(image.get_array()) > 0
    assert plot_plan(plan, context.environment, tmp_path / "real.png").stat().st_size > 10_000


def test_a_block_without_poses_is_read_and_draws_no_path(plan, environment) -> None:
    """planner=segmented found no guiding path: one PFS segment over the whole problem, the heat map only."""
    empty = copy.deepcopy(plan)
    empty["guiding_path"].update(poses=[], modes=[], traversability=[], segments=[
        {"start": 0, "end": 0, "mode": "all", "method": "pfs", "planned_by": "pfs_fallback", "stances": [0, 7],
         "status": "success"}])
    block = read_guiding_path(empty)
    assert len(block.poses) == 0 and [s.planned_by for s in block.segments] == ["pfs_fallback"]
    assert segment_counts(empty) == {"pfs": 1, "ra": 0, "total": 1, "bridges": 0, "fallbacks": 1}
    figure = plan_figure(empty, environment)
    assert not _by_gid(figure, "guiding_path") and not _by_gid(figure, "guiding_path_segments")
    assert len(_by_gid(figure, "guiding_path_heat_map")) == 1


def test_clamber_view_draws_the_path_boundaries_and_heat_map(plan, tmp_path) -> None:
    import base64
    import re

    import umsgpack

    def commands(document: dict) -> dict[str, dict]:
        path = tmp_path / "plan.json"
        path.write_text(json.dumps(document))
        page = tmp_path / "plan.html"
        assert main(["view", str(path), f"out={page}"]) == 0
        found = [umsgpack.unpackb(base64.b64decode(m))
                 for m in re.findall(r'"([A-Za-z0-9+/]{40,}={0,2})"', page.read_text())]
        return {str(c.get("path")): c for c in found if c.get("type") == "set_object"}

    drawn = commands(plan)
    edges = sorted(p for p in drawn if p.startswith("/guiding_path/edge_"))
    assert edges == [f"/guiding_path/edge_{k:03d}" for k in range(4)]
    colours = [drawn[p]["object"]["materials"][0]["color"] for p in edges]
    assert colours == [int(MODE_COLOURS[m].lstrip("#"), 16) for m in plan["guiding_path"]["modes"]]
    assert {p for p in drawn if "/segment_" in p} == {"/guiding_path/segment_00_pfs",
                                                     "/guiding_path/segment_01_pfs_fallback",
                                                     "/guiding_path/segment_02_pfs"}
    heat = drawn["/guiding_path/heat_map"]["object"]["geometries"][0]["data"]
    assert len(heat["index"]["array"].data) == 2 * 24 * 3 * 4   # 24 valid cells, two uint32 triangles each
    bare = commands({k: v for k, v in plan.items() if k != "guiding_path"})
    assert not [p for p in bare if p.startswith("/guiding_path")]


def test_a_segmented_plan_carries_a_block_that_draws_and_validates(tmp_path) -> None:
    """planner=segmented (Segmentation + PFS) on walk_flat_with_wall: its plan's block through plot= and validate."""
    from clamber.app.cli import compose, run_plan

    out = tmp_path / "segmented.json"
    cfg, registry = compose(["env=walk_flat_with_wall", "planner=segmented", "planner.ra_planner=null",
                             "time_limit=20", f"out={out}", f"plot={tmp_path / 'segmented.png'}", "progress=false"])
    code, document = run_plan(cfg, registry, quiet=True)
    assert code == 0 and document["stats"]["validation"] == "passed"
    assert main(["validate", str(out)]) == 0
    block = read_guiding_path(document)
    assert block is not None and len(block.poses) >= 2 and block.segments
    figure = plan_figure(document, environment_from_document(document["environment"]["document"]))
    (top_path, _) = _by_gid(figure, "guiding_path")
    assert len(top_path.get_segments()) == len(block.modes)
    assert len(_by_gid(figure, "guiding_path_heat_map")) == 1
    assert (tmp_path / "segmented.png").stat().st_size > 10_000
