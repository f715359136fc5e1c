"""Anytime means anytime: Ctrl-C writes the best plan so far; the time limit stops the search."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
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
    process.send_signal(signal.SIGINT)
    process.wait(timeout=60)
    document = json.loads(out.read_text())
    assert process.returncode == 0
    assert document["status"] == "success" and document["stats"]["end_reason"] == "interrupted"
    assert document["stats"]["validation"] == "passed"


def test_time_limit_returns_with_status(tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    result = subprocess.run([*CLAMBER, "plan", "env=random_surfaces", "seed=1", "time_limit=3", f"out={out}",
                             "plot=null", "progress=false"], cwd=tmp_path, capture_output=True, text=True)
    document = json.loads(out.read_text())
    assert document["stats"]["end_reason"] in ("time_limit", "exhausted")
    assert result.returncode == (0 if document["status"] == "success" else 1)
