"""Ctrl-C during ``planner=pfs_ra``: the best plan so far is written, as PFS alone does, and no RA child is left.

The race runs on ``walk_flat_with_wall`` with an empty library of its own, so that RA exhausts it at
once and cannot win before the interrupt (with the shipped library, RA may win there: its outcome
would then depend on timing), and anytime PFS (ANA*), which keeps improving until the interrupt; the
plan PFS returns at the interrupt is valid and novel, so the library grows by it.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

CLAMBER = [sys.executable, "-m", "clamber.app.cli"]


def test_sigint_during_the_race_writes_the_best_plan_and_leaves_no_child(tmp_path: Path) -> None:
    out, library = tmp_path / "plan.json", tmp_path / "empty.sqlite"
    process = subprocess.Popen([*CLAMBER, "plan", "planner=pfs_ra", "planner.motion=''", "search=ana_star",
                                "plan_library=sqlite", f"plan_library.path={library}", "env=walk_flat_with_wall",
                                "time_limit=300", f"out={out}", "plot=null"],
                               cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    children = Path(f"/proc/{process.pid}/task/{process.pid}/children")
    seen: set[int] = set()
    for line in process.stderr:  # PFS's progress lines come once per second
        if children.exists():
            seen.update(int(pid) for pid in children.read_text().split())
        if "solutions" in line and "solutions 0" not in line:
            break
    interrupted = time.monotonic()
    process.send_signal(signal.SIGINT)
    process.communicate(timeout=60)
    returned = time.monotonic() - interrupted
    document = json.loads(out.read_text())
    assert process.returncode == 0
    assert document["status"] == "success" and document["stats"]["end_reason"] == "interrupted"
    assert document["stats"]["winner"] == "pfs" and document["stats"]["validation"] == "passed"
    race = document["stats"]["race"]
    assert race["ra_status"] == "library_exhausted"
    assert document["stats"]["library_added"] == 1   # the interrupted PFS plan is the empty library's first
    seen.add(race["ra_pid"])
    assert all(not Path(f"/proc/{pid}").exists() for pid in seen), f"left running: {seen}"
    assert returned <= 3.0, f"returned {returned:.2f} s after the interrupt"
