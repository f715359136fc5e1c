"""The ``clamber surfaces`` readers not covered elsewhere (issue 14): a PLY point cloud, a GLB mesh, a
16-bit PNG height map, each written here, and their bad inputs (exit 2, one line, no ``out=`` file)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh
from PIL import Image

from clamber.app.cli import main
from clamber.formats.environment import load_environment
from clamber.scenes import load_scene
from clamber.surfaces import scene_mesh
from clamber.surfaces.compare import recovery

FLOOR = ["start_near=[0.5,0.5,0.2]", "goal=[1.5,0.5,0.2]"]


def extract(tmp_path: Path, source: Path, *options: str) -> tuple[int, Path]:
    out = tmp_path / "env.yaml"
    return main(["surfaces", str(source), f"out={out}", *options]), out


def floor_points(count: int = 6000, z: float = 0.2, seed: int = 1) -> np.ndarray:
    """A 2 m x 1 m floor at height ``z`` with 3 mm noise."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.random(count) * 2.0, rng.random(count), rng.normal(z, 0.003, count)])


def test_a_binary_ply_point_cloud_of_a_floor_is_read(tmp_path):
    path = tmp_path / "floor.ply"
    trimesh.PointCloud(floor_points()).export(path)            # binary little-endian, vertices only
    assert path.read_bytes().startswith(b"ply\nformat binary_little_endian")
    rc, out = extract(tmp_path, path, *FLOOR)
    assert rc == 0
    surfaces = load_environment(out).surfaces
    assert surfaces and all(s.kind == "ground" and abs(s.origin[2] - 0.2) < 0.002 for s in surfaces)
    area = sum(shapely.Polygon(s.vertices_2d).area for s in surfaces)
    assert 0.8 * 2.0 <= area <= 2.0                              # inset one cell from the sampled edge


def test_a_glb_mesh_of_the_stairs_round_trips(tmp_path):
    scene = load_scene("stairs")
    path = tmp_path / "stairs.glb"
    scene_mesh(scene).export(path)
    assert path.read_bytes()[:4] == b"glTF"
    rc, out = extract(tmp_path, path, "start_near=[0,0,0]", "goal=[2.5,0,0.78]")
    assert rc == 0
    figures = recovery(scene, load_environment(out))
    assert figures.area_fraction >= 0.98 and figures.worst_offset <= 1e-5 and figures.worst_angle <= 1e-3


def test_a_16_bit_png_height_map_gives_its_two_levels(tmp_path):
    heights = np.zeros((60, 100), dtype=np.uint16)
    heights[:, 50:] = 150                                        # 150 mm with height_scale=0.001
    path = tmp_path / "step.png"
    Image.fromarray(heights).save(path)
    with Image.open(path) as image:
        assert image.mode.startswith("I;16")
    rc, out = extract(tmp_path, path, "resolution=0.02", "start_near=[0.4,0.6,0]", "goal=[1.5,0.6,0.15]")
    assert rc == 0
    levels: dict[float, float] = {}
    for s in load_environment(out).surfaces:
        levels[round(float(s.origin[2]), 3)] = levels.get(round(float(s.origin[2]), 3), 0.0) + \
            shapely.Polygon(s.vertices_2d).area
    assert sorted(levels) == [0.0, 0.15]
    assert all(0.9 * 1.2 <= a <= 1.2 for a in levels.values())    # 1 m x 1.2 m each


def bad_files(tmp_path: Path) -> dict[str, tuple[Path, list[str], str]]:
    truncated_ply = tmp_path / "cut.ply"
    truncated_ply.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                              b"property float z\nend_header\n0 0 0\n1 1\n")
    nan_ply = tmp_path / "nan.ply"
    nan_ply.write_text("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                       "property float z\nend_header\n0 0 0\n1 0 0\nnan 1 0\n0 1 0\n")
    empty_ply = tmp_path / "empty.ply"
    empty_ply.write_text("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                         "property float z\nend_header\n")
    bad_glb = tmp_path / "bad.glb"
    bad_glb.write_bytes(b"glTF\x02\x00\x00\x00garbage\x00\x01")
    rgb = tmp_path / "rgb.png"
    Image.fromarray(np.zeros((10, 10, 3), dtype=np.uint8)).save(rgb)
    cut_png = tmp_path / "cut.png"
    cut_png.write_bytes(rgb.read_bytes()[:40])
    no_resolution = tmp_path / "map.png"
    Image.fromarray(np.zeros((10, 10), dtype=np.uint16)).save(no_resolution)
    with_resolution = ["resolution=0.01", *FLOOR]
    return {"PLY does not parse": (truncated_ply, FLOOR, "not a readable mesh"),
            "PLY with NaN": (nan_ply, FLOOR, "NaN"),
            "empty PLY": (empty_ply, FLOOR, "empty"),
            "GLB does not parse": (bad_glb, FLOOR, "not a readable mesh"),
            "RGB PNG": (rgb, with_resolution, "single-channel"),
            "PNG does not parse": (cut_png, with_resolution, "not a readable PNG"),
            "PNG without resolution": (no_resolution, FLOOR, "resolution=")}


@pytest.mark.parametrize("case", ["PLY does not parse", "PLY with NaN", "empty PLY", "GLB does not parse",
                                  "RGB PNG", "PNG does not parse", "PNG without resolution"])
def test_a_bad_reader_input_is_one_line_exit_2_and_no_out_file(tmp_path, capsys, case):
    path, options, expected = bad_files(tmp_path)[case]
    rc, out = extract(tmp_path, path, *options)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("clamber: error: ") and path.name in err[0], err
    assert expected in err[0], err[0]
    assert not out.exists() and not list(tmp_path.glob(".env.yaml.*"))
