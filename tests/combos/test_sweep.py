"""Sweeps over strategies run on local cores (Hydra joblib launcher) and leave no process behind."""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

CLAMBER = [sys.executable, "-m", "clamber.app.cli"]


def _session_members(session: int) -> list[int]:
    members = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == session:  # field 6 of stat: the session id
            members.append(int(stat.parent.name))
    return members


def test_joblib_sweep_over_heuristics_validates_every_plan_and_leaves_no_child(tmp_path: Path) -> None:
    process = subprocess.Popen(
        [*CLAMBER, "plan", "-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
         "heuristic=euclidean,dijkstra_grid", "env=walk_flat_with_wall", "time_limit=3",
         "search.stop_at_first=true", "plot=null", "progress=false", f"hydra.sweep.dir={tmp_path / 'sweep'}"],
        cwd=tmp_path, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    plans = sorted((tmp_path / "sweep").glob("*/plan.json"))
    assert len(plans) == 2
    for plan in plans:
        document = json.loads(plan.read_text())
        assert document["status"] == "success" and document["stats"]["validation"] == "passed"
    assert {json.loads(p.read_text())["config"]["heuristic"]["name"] for p in plans} == {"euclidean", "dijkstra_grid"}
    for _ in range(100):  # helpers such as resource trackers exit once they see their parent gone
        if not _session_members(process.pid):
            break
        time.sleep(0.1)
    assert _session_members(process.pid) == []


def test_a_bad_value_in_any_job_stops_the_sweep_before_any_job_runs(tmp_path: Path) -> None:
    """Every job's config is composed and checked first: one line, exit 2, no job folder, no plan."""
    result = subprocess.run(
        [*CLAMBER, "plan", "-m", "hydra/launcher=joblib", "heuristic=euclidean,dijkstra_grid",
         "edge_cost.distance.w_step=3,-20", "env=walk_flat_with_wall", "time_limit=3", "plot=null",
         "progress=false", f"hydra.sweep.dir={tmp_path / 'sweep'}"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines() == [
        "clamber: error: sweep job heuristic=euclidean edge_cost.distance.w_step=-20: "
        "edge_cost.distance.w_step must be ≥ 0, got -20"]
    assert not (tmp_path / "sweep").exists() and list(tmp_path.iterdir()) == []
