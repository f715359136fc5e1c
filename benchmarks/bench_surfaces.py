#!/usr/bin/env python
"""``clamber surfaces`` figures (issue 14): round trips, a depth-camera cloud, a large height map.

1. Every builtin scene → its mesh (:func:`clamber.surfaces.scene_mesh`) → ``clamber surfaces`` →
   area recovered, worst plane offset and normal, largest spurious surface; both convex splits
   (``method=hertel_mehlhorn`` and ``method=triangles``) give their piece counts.
2. A synthetic depth camera over rubble_corridor: ``--points`` samples on the surfaces, 5 mm noise,
   occlusion from one viewpoint by an angular z-buffer (the nearest sample per 0.03° × 0.03° ray
   bin is seen); extraction time, figures, then ``clamber plan`` on the extracted environment and
   ``clamber validate plan.json env=<original>``.
3. A 1000 × 1000 height map (a step field) through ``resolution=0.01``.

    .venv/bin/python benchmarks/bench_surfaces.py [--points 1000000] [--skip-plan]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from clamber.app.cli import main as _clamber
from clamber.formats.environment import load_environment
from clamber.scenes import list_scenes, load_scene
from clamber.surfaces import scene_mesh
from clamber.surfaces.compare import recovery


def clamber(argv: list[str]) -> int:
    """``clamber ARGV`` in process, its stdout (the ``out=`` line) silenced."""
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        return _clamber(argv)


def start_file(environment, path: Path) -> Path:
    path.write_text(yaml.safe_dump({"start": environment.document["start"], "goal": environment.document["goal"]}))
    return path


def round_trips(folder: Path) -> None:
    print("scene                 area%   offset(m)  normal(deg) spurious(m2)  pieces HM / triangles   s")
    for info in list_scenes():
        scene = load_scene(info.name)
        mesh = folder / f"{info.name}.obj"
        scene_mesh(scene).export(mesh)
        start = start_file(scene, folder / f"{info.name}_start.yaml")
        counts = []
        for method in ("triangles", "hertel_mehlhorn"):
            out = folder / f"{info.name}_{method}.yaml"
            began = time.perf_counter()
            rc = clamber(["surfaces", str(mesh), f"out={out}", f"start={start}", "undersides=true",
                          f"method={method}"])
            seconds = time.perf_counter() - began
            counts.append(len(load_environment(out).surfaces) if rc == 0 else -1)
        r = recovery(scene, load_environment(out))
        print(f"{info.name:20s} {100 * r.area_fraction:6.2f}  {r.worst_offset:9.2e}  {r.worst_angle:9.2e}  "
              f"{r.largest_spurious:11.2e}  {counts[1]:6d} / {counts[0]:<6d} {seconds:6.2f}", flush=True)


def depth_camera(scene, count: int, viewpoint: np.ndarray, noise: float, seed: int = 0) -> np.ndarray:
    """Samples on the surfaces seen from ``viewpoint``: the nearest per angular bin, plus range noise."""
    rng = np.random.default_rng(seed)
    areas, triangles = [], []
    for surface in scene.surfaces:
        v = surface.vertices
        for k in range(1, len(v) - 1):
            triangles.append((v[0], v[k], v[k + 1]))
            areas.append(np.linalg.norm(np.cross(v[k] - v[0], v[k + 1] - v[0])) / 2)
    areas = np.asarray(areas)
    pick = rng.choice(len(triangles), size=int(count * 4), p=areas / areas.sum())
    a, b, c = (np.asarray([t[i] for t in triangles])[pick] for i in range(3))
    r1, r2 = rng.random((2, len(pick)))
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    points = a + (b - a) * r1[:, None] + (c - a) * r2[:, None]
    ray = points - viewpoint
    distance = np.linalg.norm(ray, axis=1)
    azimuth, elevation = np.arctan2(ray[:, 1], ray[:, 0]), np.arcsin(ray[:, 2] / distance)
    bins = np.round(np.degrees(azimuth) / 0.03).astype(np.int64) * 100_000 + np.round(
        np.degrees(elevation) / 0.03).astype(np.int64)
    order = np.lexsort((distance, bins))
    first = np.concatenate([[True], bins[order][1:] != bins[order][:-1]])
    seen = order[first]
    depth = points[seen] - viewpoint
    depth *= (1 + rng.normal(0, noise, len(seen)) / np.linalg.norm(depth, axis=1))[:, None]
    cloud = viewpoint + depth
    return cloud[rng.permutation(len(cloud))[:count]]


def cloud_benchmark(folder: Path, points: int, plan: bool) -> None:
    scene = load_scene("rubble_corridor")
    lo, hi = np.min([s.vertices.min(axis=0) for s in scene.surfaces], axis=0), np.max(
        [s.vertices.max(axis=0) for s in scene.surfaces], axis=0)
    viewpoint = np.array([lo[0] - 1.0, (lo[1] + hi[1]) / 2, hi[2] + 1.5])
    cloud = depth_camera(scene, points, viewpoint, 0.005)
    path = folder / "rubble_corridor_camera.npy"
    np.save(path, cloud)
    out = folder / "rubble_corridor_camera.yaml"
    began = time.perf_counter()
    rc = clamber(["surfaces", str(path), f"out={out}", f"start={start_file(scene, folder / 'rc_start.yaml')}"])
    seconds = time.perf_counter() - began
    print(f"depth camera rubble_corridor: {len(cloud)} points, exit {rc}, {seconds:.2f} s", flush=True)
    if rc != 0:
        return
    print(f"  {recovery(scene, load_environment(out))}")
    if plan:
        original = folder / "rubble_corridor.yaml"
        original.write_text(yaml.safe_dump(scene.document))
        plan_file = folder / "plan.json"
        env = dict(os.environ)
        for command in (["plan", f"env={out}", f"out={plan_file}", "time_limit=60", "plot=null"],
                        ["validate", str(plan_file), f"env={original}"]):
            done = subprocess.run([sys.executable, "-m", "clamber.app.cli", *command], capture_output=True,
                                  text=True, env=env)
            lines = (done.stdout + done.stderr).strip().splitlines()
            print(f"  clamber {command[0]}: exit {done.returncode}", flush=True)
            for line in (lines[-1:] if command[0] == "plan" else lines[:8]):
                print(f"    {line}")


def heightmap_benchmark(folder: Path) -> None:
    rng = np.random.default_rng(0)
    blocks = rng.integers(0, 4, size=(10, 10)) * 0.1   # a 10 x 10 field of 1 m blocks, 0-30 cm high
    heights = np.kron(blocks, np.ones((100, 100)))
    path = folder / "field.npy"
    np.save(path, heights)
    out = folder / "field.yaml"
    began = time.perf_counter()
    rc = clamber(["surfaces", str(path), f"out={out}", "resolution=0.01", "start_near=[0.5,0.5,0.3]",
                  "goal=[9.5,9.5,0.3]", "goal_radius=0.5"])
    print(f"height map 1000 x 1000: exit {rc}, {time.perf_counter() - began:.2f} s", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--skip-plan", action="store_true")
    parser.add_argument("--only", choices=("roundtrip", "cloud", "heightmap"))
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as folder:
        if args.only in (None, "roundtrip"):
            round_trips(Path(folder))
        if args.only in (None, "cloud"):
            cloud_benchmark(Path(folder), args.points, not args.skip_plan)
        if args.only in (None, "heightmap"):
            heightmap_benchmark(Path(folder))


if __name__ == "__main__":
    main()
