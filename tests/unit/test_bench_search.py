"""benchmarks/bench_search.py (and bench_search_plans.py): the comparison logic of the issue-10 speed benchmark (no timings asserted)."""
from __future__ import annotations

import copy
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("bench_search", ROOT / "benchmarks" / "bench_search.py")
bench_search = sys.modules.setdefault("bench_search", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(bench_search)  # type: ignore[union-attr]
bench_search_plans = sys.modules["bench_search_plans"]

STANCES = [
    {"contacts": {"left_foot": {"position": [0.0, 0.1, 0.0], "quaternion": [0.0, 0.0, 0.0, 1.0], "surface": 0},
                  "right_foot": {"position": [0.0, -0.1, 0.0], "quaternion": [0.0, 0.0, 0.0, 1.0], "surface": 0}}},
    {"contacts": {"left_foot": {"position": [0.3, 0.1, 0.0], "quaternion": [0.0, 0.0, 0.0, 1.0], "surface": 1},
                  "right_foot": {"position": [0.0, -0.1, 0.0], "quaternion": [0.0, 0.0, 0.0, 1.0], "surface": 0}}},
]


def _plan(stances, cost=3.5, status="success"):
    return {"status": status, "stances": stances, "solutions": [{"time_s": 0.1, "cost": cost}]}


def test_plan_difference_names_what_differs():
    other = copy.deepcopy(STANCES)
    assert bench_search_plans.plan_difference(STANCES, other) == ("identical", 0.0)
    other[1]["contacts"]["left_foot"]["quaternion"] = [-0.0, -0.0, -0.0, -1.0]  # the same rotation
    assert bench_search_plans.plan_difference(STANCES, other) == ("equal", 0.0)
    other[1]["contacts"]["left_foot"]["position"][0] += 1e-3
    verdict, worst = bench_search_plans.plan_difference(STANCES, other)
    assert verdict.startswith("different: max |Δ| 0.001") and worst == pytest.approx(1e-3)
    other = copy.deepcopy(STANCES)
    other[1]["contacts"]["left_foot"]["surface"] = 2
    assert bench_search_plans.plan_difference(STANCES, other)[0] == "different: stance 1 left_foot on surface 1 vs 2"
    assert bench_search_plans.plan_difference(STANCES, STANCES[:1])[0] == "different: 2 vs 1 stances"


def test_describe_reports_cost_and_status_differences():
    same = bench_search_plans.describe("final plan", _plan(STANCES), _plan(copy.deepcopy(STANCES)))
    assert same == "final plan: same plan (identical, 2 stances, cost 3.500000)"
    moved = copy.deepcopy(STANCES)
    moved[1]["contacts"]["left_foot"]["position"][0] += 2e-12
    assert bench_search_plans.describe("final plan", _plan(STANCES), _plan(moved)) == \
        "final plan: same plan (equal to 2e-12, 2 stances, cost 3.500000)"
    cheaper = bench_search_plans.describe("final plan", _plan(STANCES), _plan(STANCES, cost=3.25))
    assert cheaper == "final plan: identical; cost 3.500000 vs 3.250000"
    failed = bench_search_plans.describe("first solution", _plan(STANCES), _plan([], status="failure"))
    assert failed == "first solution: status success vs failure"
    assert bench_search_plans.is_prefix([3.0, 2.5], [3.0, 2.5, 2.0]) and not bench_search_plans.is_prefix([3.0, 2.4], [3.0, 2.5])


def test_same_revision_on_both_sides_gives_identical_plans(tmp_path):
    """HEAD against HEAD on fixed work: the tool must find the same work and the same plan, from two trees."""
    out = tmp_path / "r.json"
    rc = bench_search.main(["--baseline", "HEAD", "--current", "HEAD", "--scenes", "flat", "--seeds", "0",
                            "--repeats", "1", "--fixed-expansions", "20", "--json", str(out),
                            "--markdown", str(tmp_path / "r.md")])
    assert rc == 0
    result = json.loads(out.read_text())
    (row,) = result["rows"]
    assert row["final_same"] and row["same_work"] and row["same_costs"], row["verdicts"]
    assert row["verdicts"][0].startswith("final plan: same plan (identical, ")
    assert result["validation_failures"] == [] and result["bench"]["plans_validated"] == 2
    assert [r["expansions"] for r in result["runs"]] == [20, 20]
    files = result["bench"]["code"]
    assert files["baseline"] != files["current"]  # two worktrees, each running its own code
    assert all(not Path(f).is_relative_to(ROOT) for f in files.values())
    assert "same plan (identical" in (tmp_path / "r.md").read_text()
    listed = subprocess.run(["git", "-C", str(ROOT), "worktree", "list"], capture_output=True, text=True).stdout
    for tree in result["bench"]["trees"].values():  # both worktrees removed
        assert tree not in listed and not Path(tree).exists()


def test_a_revision_importing_another_trees_code_is_refused(tmp_path):
    """A tree without its own clamber package falls through to the installed one: that run is refused."""
    (tmp_path / "core/clamber/app").mkdir(parents=True)
    (tmp_path / "core/clamber/app/cli.py").write_text("")  # looks like a grouped core, is not a package
    impostor = bench_search.Revision("baseline", "fake", tmp_path)
    with pytest.raises(RuntimeError, match="imported code from outside its tree"):
        bench_search.plan(impostor, "flat", 0, 1e6, tmp_path, ("max_expansions=5",))
