"""Anytime means anytime: Ctrl-C writes the best plan so far; the time limit stops the search.

Both are measured: the command returns within 1 s of the interrupt, and a
time limit of T s adds at most T + 1 s to the command's run time (start-up,
imports and scene loading measured by the same command with a 0.01 s limit).
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

CLAMBER = [sys.executable, "-m", "clamber.app.cli"]


def test_sigint_writes_best_plan_so_far(tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    process = subprocess.Popen([*CLAMBER, "plan", "env=flat", "time_limit=300", f"out={out}", "plot=null"],
                               cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    for line in process.stderr:  # progress lines come once per second
        if "solutions" in line and "solutions 0" not in line:
            break
    interrupted = time.monotonic()
    process.send_signal(signal.SIGINT)
    process.wait(timeout=60)
    returned = time.monotonic() - interrupted
    document = json.loads(out.read_text())
    assert process.returncode == 0
    assert document["status"] == "success" and document["stats"]["end_reason"] == "interrupted"
    assert document["stats"]["validation"] == "passed"
    assert returned <= 1.0, f"returned {returned:.2f} s after the interrupt"


def _timed_plan(tmp_path: Path, time_limit: float) -> tuple[float, subprocess.CompletedProcess, dict]:  # type: ignore[type-arg]
    out = tmp_path / f"plan_{time_limit:g}.json"
    start = time.monotonic()
    result = subprocess.run([*CLAMBER, "plan", "env=random_surfaces", "seed=1", f"time_limit={time_limit:g}",
                             f"out={out}", "plot=null", "progress=false"], cwd=tmp_path, capture_output=True,
                            text=True, timeout=120)
    return time.monotonic() - start, result, json.loads(out.read_text())


def test_time_limit_returns_with_status(tmp_path: Path) -> None:
    baseline, _, _ = _timed_plan(tmp_path, 0.01)
    limit = 3.0
    wall, result, document = _timed_plan(tmp_path, limit)
    assert document["stats"]["end_reason"] in ("time_limit", "exhausted")
    assert result.returncode == (0 if document["status"] == "success" else 1)
    assert wall - baseline <= limit + 1.0, f"{wall:.2f} s with time_limit={limit:g}, {baseline:.2f} s with 0.01"
