#!/usr/bin/env python
"""CES on a folder of plans, before/after in one run — a script, not a test.

Runs the ``ces`` motion generator (``clamber motion PLAN method=ces``, Ch. IV §4.3) on every plan file
of a folder (``p*.json`` by default, e.g. kinematics-checked PFS plans of ``random_surfaces``) and
prints, per version, the success count, the failure reasons (``transition k (ee type), frame i/n:
reason (links)``) and the CES seconds per plan (mean and median; a failed plan's time is counted up to
its failure; and the median over the plans every version moves, the same work). Every successful trajectory is re-checked frame by frame by the generator's own checks
(joint limits, balance, collisions) — they are what ``ok`` means.

With ``--before FOLDER`` (a folder holding an older ``clamber_kinematics`` package, put first on
``PYTHONPATH`` of a worker process) both versions run in the same run, one process at a time,
alternating which goes first from one plan to the next, so that the two are measured on the same
machine under the same load::

    mkdir -p /tmp/ces-before && git archive HEAD~1 plugins/clamber_kinematics | tar -x -C /tmp/ces-before
    .venv/bin/python benchmarks/bench_ces.py /work/data/ces_tuning --before /tmp/ces-before/plugins \\
        --out bench-ces.json
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any


def worker(options: list[str]) -> None:
    """Read plan paths on stdin, answer each with its CES record as one JSON line."""
    from clamber.registry import build_registry

    import clamber_kinematics
    from clamber_kinematics.commands import motion_generator
    from clamber_kinematics.planfile import plan_sequence, read_plan

    registry = build_registry()
    node: dict[str, Any] = {"name": "ces"}
    for option in options:
        key, value = option.split("=", 1)
        node[key] = json.loads(value) if value[:1] in "-0123456789tf[{" else value
    print(json.dumps({"clamber_kinematics": clamber_kinematics.__file__}), flush=True)
    for line in sys.stdin:
        path = line.strip()
        data = read_plan(path)
        stances, actions = plan_sequence(data.document, data.environment, path)
        generator = motion_generator(data.environment, data.robot, node, registry)
        started = time.perf_counter()
        result = generator.generate(stances, actions)
        seconds = time.perf_counter() - started
        print(json.dumps({"plan": path, "status": result.status, "reason": result.reason,
                          "message": result.message, "transitions": len(actions), "frames": len(result.q),
                          "seconds": round(seconds, 3)}), flush=True)


def summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Success count, failure reasons and seconds per plan of one version's records."""
    seconds = [r["seconds"] for r in records]
    return {"plans": len(records), "ok": sum(r["status"] == "ok" for r in records),
            "reasons": dict(collections.Counter(r["reason"] for r in records if r["status"] != "ok")),
            "mean_s": round(statistics.mean(seconds), 2) if seconds else None,
            "median_s": round(statistics.median(seconds), 2) if seconds else None}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("folder", nargs="?", help="folder of plan files")
    parser.add_argument("--pattern", default="p*.json")
    parser.add_argument("--before", help="folder holding an older clamber_kinematics package")
    parser.add_argument("--option", action="append", default=[], help="a CES option KEY=VALUE (repeatable)")
    parser.add_argument("--out", help="write every record and the summaries here (JSON)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.option)
        return 0
    if args.folder is None:
        parser.error("the folder of plans is required")
    plans = [p for p in sorted(Path(args.folder).glob(args.pattern))
             if json.loads(p.read_text()).get("status") == "success"]     # a no_plan file has no motion
    if not plans:
        parser.error(f"no successful {args.pattern} plan in {args.folder}")
    command = [sys.executable, __file__, "--worker", *(f"--option={o}" for o in args.option)]
    versions = {"after": ""} if args.before is None else {"before": args.before, "after": ""}
    workers = {}
    for name, path in versions.items():
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (path, os.environ.get("PYTHONPATH")) if p)}
        workers[name] = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
        print(f"{name}: {workers[name].stdout.readline().strip()}", file=sys.stderr)  # type: ignore[union-attr]
    records: dict[str, list[dict[str, Any]]] = {name: [] for name in versions}
    for i, plan in enumerate(plans):
        order = list(versions) if i % 2 == 0 else list(versions)[::-1]
        for name in order:
            process = workers[name]
            process.stdin.write(f"{plan}\n")  # type: ignore[union-attr]
            process.stdin.flush()  # type: ignore[union-attr]
            record = json.loads(process.stdout.readline())  # type: ignore[union-attr]
            records[name].append(record)
            print(f"{name:6s} {plan.name}: {record['status']} {record['seconds']:.1f} s "
                  f"{record['message'] or ''}", file=sys.stderr, flush=True)
    for process in workers.values():
        process.stdin.close()  # type: ignore[union-attr]
        process.wait()
    summaries = {name: summary(rs) for name, rs in records.items()}
    both = [k for k in range(len(plans)) if all(rs[k]["status"] == "ok" for rs in records.values())]
    for name, rs in records.items():     # the time of the same work: the plans every version moves
        seconds = [rs[k]["seconds"] for k in both]
        summaries[name]["ok_by_all"] = len(both)
        summaries[name]["median_s_ok_by_all"] = round(statistics.median(seconds), 2) if seconds else None
    print(json.dumps(summaries, indent=1))
    print(f"load average: {os.getloadavg()}")
    if args.out:
        Path(args.out).write_text(json.dumps({"summaries": summaries, "records": records}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
