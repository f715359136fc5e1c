"""`clamber surfaces` (issue 14, parts 1 and 3): environments from meshes, clouds and height maps."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import clamber.registry
from clamber.app.cli import main
from clamber.formats.environment import load_environment
from clamber.hookspecs import hookimpl
from clamber.interfaces.surface_source import SceneGeometry, SurfaceSource
from clamber.scenes import load_scene
from clamber.surfaces import scene_mesh
from clamber.surfaces.compare import recovery
from clamber.surfaces.convex import convex_pieces


def start_file(environment, path: Path) -> Path:
    path.write_text(yaml.safe_dump({"start": environment.document["start"], "goal": environment.document["goal"]}))
    return path


def extract(tmp_path: Path, source: Path, *options: str) -> tuple[int, Path]:
    out = tmp_path / "env.yaml"
    return main(["surfaces", str(source), f"out={out}", *options]), out


@pytest.mark.parametrize("name", ["flat", "stairs", "rubble_corridor"])
def test_a_builtin_scene_survives_the_mesh_round_trip(tmp_path, name):
    scene = load_scene(name)
    mesh = tmp_path / f"{name}.obj"
    scene_mesh(scene).export(mesh)
    rc, out = extract(tmp_path, mesh, f"start={start_file(scene, tmp_path / 'start.yaml')}")
    assert rc == 0
    figures = recovery(scene, load_environment(out))
    assert figures.area_fraction >= 0.98
    assert figures.worst_offset <= 0.01 and figures.worst_angle <= 1.0
    assert figures.largest_spurious <= 0.01


def noisy_cloud(scene, density: float, noise: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    points = []
    for surface in scene.surfaces:
        v = surface.vertices
        for k in range(1, len(v) - 1):
            a, b, c = v[0], v[k], v[k + 1]
            n = rng.poisson(np.linalg.norm(np.cross(b - a, c - a)) / 2 * density)
            r1, r2 = rng.random((2, n))
            flip = r1 + r2 > 1
            r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
            points.append(a + np.outer(r1, b - a) + np.outer(r2, c - a))
    points = np.concatenate(points)
    return points + rng.normal(0.0, noise, points.shape)


def test_a_noisy_point_cloud_of_the_stairs_gives_an_environment_that_loads(tmp_path):
    scene = load_scene("stairs")
    cloud = tmp_path / "stairs.npy"
    np.save(cloud, noisy_cloud(scene, 1000.0, 0.005))
    rc, out = extract(tmp_path, cloud, f"start={start_file(scene, tmp_path / 'start.yaml')}")
    assert rc == 0
    environment = load_environment(out)
    assert {s.kind for s in environment.surfaces} == {"ground"}
    figures = recovery(scene, environment)
    # measured: 85.5 % of the area (inset one cell), offsets 1.5 mm, normals 0.33 deg, spurious 1.4e-6 m^2
    assert figures.area_fraction >= 0.8 and figures.worst_offset <= 0.005 and figures.worst_angle <= 1.0
    assert figures.largest_spurious <= 1e-3


def test_a_height_map_of_a_step_gives_its_two_levels(tmp_path):
    heights = np.zeros((60, 100))
    heights[:, 50:] = 0.15   # x >= 1.0 m is a 15 cm step up
    path = tmp_path / "step.npy"
    np.save(path, heights)
    rc, out = extract(tmp_path, path, "resolution=0.02", "origin=[0,0,0]", "start_near=[0.4,0.6,0]",
                      "goal=[1.5,0.6,0.15]")
    assert rc == 0
    environment = load_environment(out)
    import shapely

    levels: dict[float, float] = {}
    for s in environment.surfaces:
        assert s.kind == "ground" and s.normal[2] > np.cos(np.radians(1.0))
        level = round(float(s.origin[2]), 3)
        levels[level] = levels.get(level, 0.0) + shapely.Polygon(s.vertices_2d).area
    assert sorted(levels) == [0.0, 0.15]
    assert 0.9 * 1.2 <= levels[0.0] <= 1.2 and 0.9 * 1.2 <= levels[0.15] <= 1.2   # 1 m x 1.2 m each
    feet = [c.position for c in environment.start]
    assert abs(np.linalg.norm(feet[0] - feet[1]) - 0.2) < 1e-6


def test_hertel_mehlhorn_merges_the_triangles_of_an_l_shape_into_convex_pieces():
    import shapely

    l_shape = shapely.Polygon([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)])
    merged, triangles = convex_pieces(l_shape), convex_pieces(l_shape, "triangles")
    assert len(triangles) == 4 and len(merged) == 3   # the greedy merge of this triangulation (optimum: 2)
    for ring in merged:
        piece = shapely.Polygon(ring)
        assert piece.convex_hull.area == pytest.approx(piece.area) and piece.exterior.is_ccw
    assert sum(shapely.Polygon(r).area for r in merged) == pytest.approx(3.0)


def bad_inputs(tmp_path: Path) -> dict[str, tuple[Path, list[str], str]]:
    garbage = tmp_path / "broken.obj"
    garbage.write_bytes(b"v 1 2\nf 1 2 9\n\x00\xff")
    empty = tmp_path / "empty.npy"
    np.save(empty, np.zeros((0, 3)))
    nans = tmp_path / "nans.npy"
    np.save(nans, np.array([[0.0, 0.0, 0.0], [1.0, np.nan, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]))
    sliver = tmp_path / "tiny.obj"
    sliver.write_text("v 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nf 1 2 3\n")
    heightmap = tmp_path / "map.png"
    from PIL import Image

    Image.fromarray(np.zeros((10, 10), dtype=np.uint16)).save(heightmap)
    goal = ["goal=[0,0,0]", "start_near=[0,0,0]"]
    return {"does not parse": (garbage, goal, "broken.obj"), "empty cloud": (empty, goal, "empty"),
            "NaNs": (nans, goal, "NaN"), "no planar region": (sliver, goal, "no planar region"),
            "no resolution": (heightmap, goal, "resolution=")}


@pytest.mark.parametrize("case", ["does not parse", "empty cloud", "NaNs", "no planar region", "no resolution"])
def test_bad_input_is_one_line_exit_2_and_no_out_file(tmp_path, capsys, case):
    path, options, expected = bad_inputs(tmp_path)[case]
    rc, out = extract(tmp_path, path, *options)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("clamber: error: ") and str(path.name) in err[0]
    assert expected in err[0]
    assert not out.exists() and not list(tmp_path.glob(".env.yaml.*"))


class Grid(SurfaceSource):
    """A third party's reader: a ``.grid`` text file "x0 y0 x1 y1 z" of one flat rectangle."""

    def read(self, path, options):
        x0, y0, x1, y1, z = (float(w) for w in path.read_text().split())
        points = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
        return SceneGeometry(points, np.array([[0, 1, 2], [0, 2, 3]]))


class GridPlugin:
    @hookimpl
    def clamber_surface_sources(self):
        return {".grid": Grid}


def test_a_third_party_surface_source_registered_through_the_hook_is_used(tmp_path, monkeypatch):
    build = clamber.registry.build_registry

    def with_grid(*args, **kwargs):
        registry = build(*args, **kwargs)
        registry.manager.register(GridPlugin(), name="grid_reader")
        return registry
    monkeypatch.setattr(clamber.registry, "build_registry", with_grid)
    path = tmp_path / "floor.grid"
    path.write_text("0 0 2 1 0.3")
    rc, out = extract(tmp_path, path, "start_near=[0.5,0.5,0.3]", "goal=[1.5,0.5,0.3]")
    assert rc == 0
    (surface,) = load_environment(out).surfaces
    assert surface.kind == "ground" and surface.origin[2] == pytest.approx(0.3)
    import shapely

    assert shapely.Polygon(surface.vertices_2d).area == pytest.approx(2.0)


def test_a_region_out_of_reach_of_the_start_is_dropped_and_counted(tmp_path, capsys):
    mesh = tmp_path / "two_floors.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 4 0 0\nv 5 0 0\nv 5 1 0\nv 4 1 0\n"
                    "f 1 2 3\nf 1 3 4\nf 5 6 7\nf 5 7 8\n")
    rc, out = extract(tmp_path, mesh, "start_near=[0.5,0.5,0]", "goal=[0.8,0.5,0]", "reach=1.0")
    assert rc == 0
    (floor,) = load_environment(out).surfaces
    assert floor.origin[0] == pytest.approx(0.5)
    assert "1 farther than reach=1 m from the start's regions" in capsys.readouterr().err


def test_an_ascii_pcd_cloud_of_a_floor_is_read(tmp_path):
    rng = np.random.default_rng(1)
    points = np.column_stack([rng.random(4000) * 2.0, rng.random(4000), rng.normal(0.2, 0.005, 4000)])
    path = tmp_path / "floor.pcd"
    header = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
              f"WIDTH {len(points)}\nHEIGHT 1\nPOINTS {len(points)}\nDATA ascii\n")
    path.write_text(header + "\n".join(" ".join(f"{v:.5f}" for v in p) for p in points) + "\n")
    rc, out = extract(tmp_path, path, "start_near=[0.5,0.5,0.2]", "goal=[1.5,0.5,0.2]")
    assert rc == 0
    surfaces = load_environment(out).surfaces
    assert all(s.kind == "ground" and abs(s.origin[2] - 0.2) < 0.002 for s in surfaces)


def crease_cloud(seed: int = 0) -> tuple[np.ndarray, list[tuple[np.ndarray, float]]]:
    """A flat 0.6 m square at z = 0 and, beyond x = 0.6 m, a second one 1 cm higher tilted 6° about y:
    neighbours across the crease agree within the default 10° / 2 cm, so region growing joins them."""
    rng = np.random.default_rng(seed)
    xy = rng.random((40_000, 2)) * [1.2, 0.6]
    tilt = np.radians(6.0)
    far = xy[:, 0] > 0.6
    z = np.where(far, 0.01 + (xy[:, 0] - 0.6) * np.tan(tilt), 0.0)
    points = np.column_stack([xy, z]) + rng.normal(0.0, 0.002, (len(xy), 3))
    planes = [(np.array([0.0, 0.0, 1.0]), 0.0),
              (np.array([-np.sin(tilt), 0.0, np.cos(tilt)]), float(np.cos(tilt) * 0.01 - np.sin(tilt) * 0.6))]
    return points, planes


def test_two_planes_a_crease_apart_are_split_apart(tmp_path, capsys):
    points, planes = crease_cloud()
    path = tmp_path / "crease.npy"
    np.save(path, points)
    rc, out = extract(tmp_path, path, "start_near=[0.3,0.3,0]", "goal=[0.9,0.3,0.04]")
    assert rc == 0
    environment = load_environment(out)
    worst: dict[int, tuple[float, float]] = {}
    for s in environment.surfaces:
        # the plane each surface lies on: the one its centre is nearest to
        k = min(range(2), key=lambda i: abs(float(planes[i][0] @ s.origin) - planes[i][1]))
        angle = float(np.degrees(np.arccos(np.clip(s.normal @ planes[k][0], -1, 1))))
        offset = float(np.max(np.abs(s.vertices @ planes[k][0] - planes[k][1])))
        worst[k] = tuple(max(a, b) for a, b in zip(worst.get(k, (0.0, 0.0)), (angle, offset)))
    assert sorted(worst) == [0, 1]                     # both planes are there, neither absorbed
    assert all(angle <= 0.5 and offset <= 0.003 for angle, offset in worst.values()), worst
    document = yaml.safe_load(out.read_text())
    (band,) = document["obstacles"]                    # the inset band and the crease strip stay obstacles
    assert len(band["mesh"]["triangles"]) > 0


def test_merged_planes_without_the_split_are_one_tilted_region():
    """The same crease through region growing alone (flatness above the 6 cm sag): one region, ~3° off."""
    from collections import Counter

    from clamber.interfaces.surface_source import SceneGeometry
    from clamber.surfaces.planes import point_regions

    points, _ = crease_cloud()
    merged = point_regions(SceneGeometry(points), np.radians(10.0), 0.02, 0.02, 1.0, None, Counter())
    split = point_regions(SceneGeometry(points), np.radians(10.0), 0.02, 0.02, 0.005, None, Counter())
    assert len(merged) == 1 and len(split) == 2
    assert 1.5 <= np.degrees(np.arccos(merged[0].normal[2])) <= 4.5


def test_a_dense_floor_on_a_voxel_face_is_averaged_onto_its_plane_not_into_two_layers():
    """A floor at z = 0 with 5 mm noise, 100 points per 2 cm voxel: the voxel means alone form two layers
    about ±4 mm (the noise split by the face z = 0); moved onto the 3 x 3 x 3 block means they lie within
    a fraction of a millimetre of the plane (voxels 4 cm or more inside the patch's edges)."""
    from clamber.surfaces.planes import voxel_average

    rng = np.random.default_rng(3)
    points = np.column_stack([rng.random((250_000, 2)) * 0.5, rng.normal(0.0, 0.005, 250_000)])
    cells = np.floor((points - points.mean(axis=0)) / 0.02).astype(np.int64)   # voxel_average's grid
    _, inverse = np.unique(cells, axis=0, return_inverse=True)
    voxel_means = np.stack([np.bincount(inverse.ravel(), points[:, k]) for k in range(3)], axis=1) \
        / np.bincount(inverse.ravel())[:, None]
    averaged, _, noise = voxel_average(points, None, 0.02)
    assert len(averaged) == len(voxel_means)
    inner = np.all((voxel_means[:, :2] > 0.04) & (voxel_means[:, :2] < 0.46), axis=1) \
        & (np.abs(voxel_means[:, 2]) < 0.01)          # not the few voxels of 1-3 outlying points
    assert np.median(np.abs(voxel_means[inner, 2])) > 0.003                       # the two layers
    assert np.max(np.abs(averaged[inner, 2])) < 0.0005 and np.nanmedian(noise) < 0.0005
