#!/usr/bin/env python
"""RA before/after in one run — a script, not a test: two versions of clamber_library, alternating, and PFS.

Two worker processes plan the same test environments (``random_surfaces`` seeds of
:data:`clamber_library.datagen.TEST_SEEDS`) with ``planner=ra`` on the first 200 plans of the shipped
library (``bench_library.py``'s ``ra200``, RA without motion): one imports the clamber_library of
``--before`` (a folder holding an older ``clamber_library`` package, put first on ``PYTHONPATH``), the
other the installed one. Per environment PFS runs once (in the current worker), then both RAs, the
one that goes first alternating from one environment to the next; one process plans at a time. Each
plan is validated (``bench_library.plan_once``). Prints, per version, the found / exhausted counts and
the median time to the first valid plan of RA and PFS on the environments all three solve, and the
load average.

Usage (the older package from a commit, e.g. the one before the change)::

    mkdir -p /tmp/before && git archive 1eb9670 plugins/clamber_library | tar -x -C /tmp/before
    .venv/bin/python benchmarks/bench_library_ab.py --before /tmp/before/plugins --environments 30 --out ab.json

(``--feasibility quasistatic``: the quasi-static pipeline the documented runs used, before the experiment
checked kinematics as well.)
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def worker(folder: Path, feasibility: str) -> None:
    """Read ``seed planner`` lines on stdin, answer each with its benchmark record as one JSON line."""
    sys.path.insert(0, str(HERE))
    import bench_library

    import clamber_library

    overrides = bench_library.planners(folder)
    common = ["experiment=ch4_library", "time_limit=60", "plot=null", "progress=false",
              *([f"feasibility=[{feasibility}]"] if feasibility else [])]
    print(json.dumps({"clamber_library": clamber_library.__file__}), flush=True)
    for line in sys.stdin:
        seed, name = line.split()
        extra = ["planner.motion=''"] if name != "pfs" else []
        print(json.dumps(bench_library.plan_once([*common, f"seed={seed}", *overrides[name], *extra]),
                         default=str), flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--before", required=True, help="folder holding the older clamber_library package")
    parser.add_argument("--environments", type=int, default=30)
    parser.add_argument("--libraries", default="bench-library-ab", help="folder for library_N.sqlite")
    parser.add_argument("--out", default="bench-library-ab.json")
    parser.add_argument("--feasibility", default="", help="feasibility checkers, comma-separated (default: the "
                        "experiment's, quasistatic,kinematics; quasistatic: the pipeline of the documented runs)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    folder = Path(args.libraries)
    if args.worker:
        worker(folder, args.feasibility)
        return 0
    sys.path.insert(0, str(HERE))
    from bench_library import make_libraries

    from clamber_library.datagen import TEST_SEEDS

    folder.mkdir(parents=True, exist_ok=True)
    make_libraries("", folder)
    command = [sys.executable, __file__, "--worker", "--before", args.before, "--libraries", str(folder),
               "--feasibility", args.feasibility]
    workers = {}
    for name, path in (("before", args.before), ("after", "")):
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (path, os.environ.get("PYTHONPATH")) if p)}
        workers[name] = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
        print(f"{name}: {workers[name].stdout.readline().strip()}", file=sys.stderr)  # type: ignore[union-attr]

    def ask(name: str, seed: int, planner: str) -> dict:
        process = workers[name]
        process.stdin.write(f"{seed} {planner}\n")  # type: ignore[union-attr]
        process.stdin.flush()  # type: ignore[union-attr]
        return json.loads(process.stdout.readline())  # type: ignore[union-attr]

    seeds = list(TEST_SEEDS)[:args.environments]
    records: dict[str, dict[int, dict]] = {"pfs": {}, "before": {}, "after": {}}
    loads = []
    for k, seed in enumerate(seeds):
        records["pfs"][seed] = ask("after", seed, "pfs")
        for name in ("before", "after") if k % 2 == 0 else ("after", "before"):
            records[name][seed] = ask(name, seed, "ra200")
        loads.append(os.getloadavg()[0])
        print(seed, *(f"{n}: {r[seed]['status']} {r[seed]['time_s']:.2f} s" for n, r in records.items()),
              f"load {loads[-1]:.1f}", file=sys.stderr, flush=True)
        Path(args.out).write_text(json.dumps({"records": records, "loads": loads}, default=str) + "\n")
    for process in workers.values():
        process.stdin.close()  # type: ignore[union-attr]
        process.wait()
    for name in ("before", "after"):
        runs = records[name]
        both = [s for s in seeds if runs[s]["valid"] and records["pfs"][s]["valid"]]
        ra = statistics.median(runs[s]["time_s"] for s in both) if both else float("nan")
        pfs = statistics.median(records["pfs"][s]["time_s"] for s in both) if both else float("nan")
        print(f"{name}: found {sum(runs[s]['valid'] for s in seeds)}/{len(seeds)}, exhausted "
              f"{sum(runs[s]['status'] == 'library_exhausted' for s in seeds)}, invalid "
              f"{sum(runs[s]['status'] == 'success' and not runs[s]['valid'] for s in seeds)}; on the {len(both)} "
              f"both solve: RA median {ra:.3f} s, PFS median {pfs:.3f} s, RA / PFS {ra / pfs:.3f}")
    print(f"load average (1 min) over the run: mean {statistics.mean(loads):.2f}, {min(loads):.2f}-{max(loads):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
