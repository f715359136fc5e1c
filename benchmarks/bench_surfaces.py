#!/usr/bin/env python
"""``clamber surfaces`` figures (issue 14): round trips, a depth-camera cloud, a large height map.

1. Every builtin scene → its mesh (:func:`clamber.surfaces.scene_mesh`) → ``clamber surfaces`` →
   area recovered, worst plane offset and normal, largest spurious surface; both convex splits
   (``method=hertel_mehlhorn`` and ``method=triangles``) give their piece counts.
2. A synthetic depth camera over rubble_corridor (:mod:`clamber.surfaces.camera`): ``--points``
   samples on the surfaces, 5 mm range noise, occlusion from one viewpoint by an angular z-buffer
   (the nearest sample per 0.03° × 0.03° ray bin is seen); extraction time and figures, with region
   growing alone (``flatness=1``: merged stones are not split) and by default; the command's wall
   time in a fresh process; then ``clamber plan`` on the extracted environment and
   ``clamber validate plan.json env=<original> contacts=geometry`` (and, for contrast, by index).
3. A 1000 × 1000 height map (a step field) through ``resolution=0.01``; with ``--baseline DIR``
   timed alternately against an older tree in fresh processes, and the environments compared.

    .venv/bin/python benchmarks/bench_surfaces.py [--points 1000000] [--skip-plan]
    git archive REV core conf | tar -x -C DIR
    .venv/bin/python benchmarks/bench_surfaces.py --only heightmap --baseline DIR [--repeats 3]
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
from clamber.surfaces.camera import default_viewpoint, depth_camera
from clamber.surfaces.command import surface_sources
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


def run_cli(command: list[str]) -> tuple[int, list[str], float]:
    """``clamber COMMAND`` in a fresh process: exit status, output lines, wall seconds (imports included)."""
    began = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "clamber.app.cli", *command], capture_output=True, text=True,
                          env=dict(os.environ))
    return done.returncode, (done.stdout + done.stderr).strip().splitlines(), time.perf_counter() - began


def cloud_benchmark(folder: Path, points: int, plan: bool) -> None:
    scene = load_scene("rubble_corridor")
    cloud = depth_camera(scene, points, default_viewpoint(scene), 0.005)
    path = folder / "rubble_corridor_camera.npy"
    np.save(path, cloud)
    start = start_file(scene, folder / "rc_start.yaml")
    out = folder / "rubble_corridor_camera.yaml"
    # region growing alone tilts the start floor with the stone it merges (the start then lies on no
    # surface): it is placed near the start point instead
    near = ["start_near=[0,0,0]", f"goal={[float(c) for c in scene.goal.position]}".replace(" ", "")]
    for label, options in (("region growing alone (flatness=1)", ["flatness=1", *near]),
                           ("default", [f"start={start}"])):
        began = time.perf_counter()
        rc = clamber(["surfaces", str(path), f"out={out}", *options])
        seconds = time.perf_counter() - began
        print(f"depth camera rubble_corridor, {label}: {len(cloud)} points, exit {rc}, {seconds:.2f} s "
              f"in process", flush=True)
        if rc == 0:
            r = recovery(scene, load_environment(out))
            print(f"  area {100 * r.area_fraction:.1f} %, worst offset {r.worst_offset * 1000:.1f} mm, worst normal "
                  f"{r.worst_angle:.2f} deg, largest spurious {r.largest_spurious:.3f} m2, "
                  f"{len(load_environment(out).surfaces)} surfaces", flush=True)
    rc, _, seconds = run_cli(["surfaces", str(path), f"out={out}", f"start={start}"])
    print(f"  clamber surfaces as a command (a fresh process, plugin imports included): exit {rc}, {seconds:.2f} s",
          flush=True)
    if not plan or rc != 0:
        return
    original = folder / "rubble_corridor.yaml"
    original.write_text(yaml.safe_dump(scene.document))
    plan_file = folder / "plan.json"
    runs = {"plan env=extracted time_limit=30": ["plan", f"env={out}", f"out={plan_file}", "time_limit=30",
                                                  "plot=null", "progress=false"],
            "validate env=original contacts=geometry": ["validate", str(plan_file), f"env={original}",
                                                        "contacts=geometry"],
            "validate env=original (by index)": ["validate", str(plan_file), f"env={original}"]}
    for label, command in runs.items():
        rc, lines, seconds = run_cli(command)
        print(f"  clamber {label}: exit {rc}, {seconds:.1f} s", flush=True)
        for line in (lines[-1:] if command[0] == "plan" else lines[:4]):
            print(f"    {line}")


HEIGHTMAP_RUN = ("import sys, time\n"
                 "from clamber.app.cli import main\n"
                 "from clamber.surfaces.command import surface_sources\n"
                 "surface_sources()\n"
                 "began = time.perf_counter()\n"
                 "rc = main(sys.argv[1:])\n"
                 "print('seconds', rc, time.perf_counter() - began)\n")


def heightmap_in_fresh_process(command: list[str], tree: Path | None) -> tuple[int, float]:
    """``clamber COMMAND`` timed inside a fresh process (imports and plugins loaded first), with the
    ``clamber`` package of ``tree`` (``git archive REV core conf`` unpacked there) when it is given."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree / "core"), *filter(None, [env.get("PYTHONPATH")])])
    done = subprocess.run([sys.executable, "-c", HEIGHTMAP_RUN, *command], capture_output=True, text=True,
                          env=env, check=True)
    _, rc, seconds = done.stdout.strip().splitlines()[-1].split()
    return int(rc), float(seconds)


def heightmap_benchmark(folder: Path, baseline: Path | None, repeats: int) -> None:
    """A 10 x 10 field of 1 m blocks as a 1000 x 1000 map; with ``baseline`` (an older tree), the two
    are run alternately in fresh processes and their environments compared."""
    rng = np.random.default_rng(0)
    blocks = rng.integers(0, 4, size=(10, 10)) * 0.1   # a 10 x 10 field of 1 m blocks, 0-30 cm high
    heights = np.kron(blocks, np.ones((100, 100)))
    path = folder / "field.npy"
    np.save(path, heights)
    options = ["resolution=0.01", "start_near=[0.5,0.5,0.3]", "goal=[9.5,9.5,0.3]", "goal_radius=0.5"]
    out = folder / "field.yaml"
    began = time.perf_counter()
    rc = clamber(["surfaces", str(path), f"out={out}", *options])
    print(f"height map 1000 x 1000: exit {rc}, {time.perf_counter() - began:.2f} s in process "
          f"(load average {os.getloadavg()[0]:.2f})", flush=True)
    if baseline is None:
        return
    seconds: dict[str, list[float]] = {"new": [], "old": []}
    for _ in range(repeats):
        for label, tree in (("new", None), ("old", baseline)):
            rc, took = heightmap_in_fresh_process(["surfaces", str(path), f"out={folder / label}.yaml", *options],
                                                  tree)
            seconds[label].append(took)
            print(f"  {label}: exit {rc}, {took:.2f} s (load average {os.getloadavg()[0]:.2f})", flush=True)
    ratios = [n / o for n, o in zip(seconds["new"], seconds["old"])]
    same = (folder / "new.yaml").read_text() == (folder / "old.yaml").read_text()
    environments = {label: load_environment(folder / f"{label}.yaml") for label in seconds}
    print(f"  new/old {np.median(ratios):.2f} (median of {repeats}; each {', '.join(f'{r:.2f}' for r in ratios)}); "
          f"median new {np.median(seconds['new']):.2f} s, old {np.median(seconds['old']):.2f} s; "
          f"environments {'identical' if same else 'DIFFER'}: "
          + ", ".join(f"{label} {len(e.surfaces)} surfaces {sum(s.area for s in e.surfaces):.4f} m2"
                      for label, e in environments.items()), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--skip-plan", action="store_true")
    parser.add_argument("--only", choices=("roundtrip", "cloud", "heightmap"))
    parser.add_argument("--baseline", type=Path, help="an older tree (git archive REV core conf | tar -x -C DIR): "
                        "the height map is timed alternately against it")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    surface_sources()   # plugins loaded once, before anything is timed in process
    with tempfile.TemporaryDirectory() as folder:
        if args.only in (None, "roundtrip"):
            round_trips(Path(folder))
        if args.only in (None, "cloud"):
            cloud_benchmark(Path(folder), args.points, not args.skip_plan)
        if args.only in (None, "heightmap"):
            heightmap_benchmark(Path(folder), args.baseline, args.repeats)


if __name__ == "__main__":
    main()
