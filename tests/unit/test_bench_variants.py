"""``bench.variants`` (clamber.app.bench_variants): Table 5.1's methods side by side in one ``clamber bench``.

Never asserts timings: the benchmark's plumbing, not a benchmark.
"""
from __future__ import annotations

import json

import pytest

from clamber.app.bench import parse_args, run_bench
from clamber.app.bench_variants import parse_variants, segment_counts, variant_markdown, variant_rows
from clamber.errors import InputError

TABLE_5_1 = ["pfs_only", "seg_pfs", "framework_mean", "framework_max"]


def test_the_experiment_lists_table_5_1s_methods_with_the_seeds_numbers():
    options, overrides = parse_args(["experiment=ch5_segmentation"])
    assert options["scenes"] == ["two_corridor", "two_staircase"] and options["seeds"] == list(range(20))
    variants = options["variants"]
    assert [v.name for v in variants] == TABLE_5_1
    assert variants[0].overrides == ()
    assert {"planner.ra_planner=null", "segmenter.split_from=1000000"} <= set(variants[1].overrides)
    assert "segmenter.decision=mean" in variants[2].overrides and "segmenter.decision=max" in variants[3].overrides
    reference = variants[3].reference["two_corridor"]
    assert (reference.success, reference.runs, reference.pfs, reference.ra, reference.total, reference.time_s) \
        == (42, 50, 2.78, 2.93, 5.71, 152.95)
    assert variants[0].reference["two_staircase"].success == 23
    chosen, _ = parse_args(["experiment=ch5_segmentation", "bench.select=[seg_pfs,pfs_only]"])
    assert [v.name for v in chosen["variants"]] == ["seg_pfs", "pfs_only"]
    plain, _ = parse_args(["scenes=[flat]"])
    assert plain["variants"] == []


@pytest.mark.parametrize("raw, words", [
    ([{"name": "a", "overrides": ["env=flat"]}], "sets a key the benchmark sets"),
    ([{"name": "a"}, {"name": "a"}], "names two variants"),
    ([{"name": "1st"}], "bench.variants[0].name"),
    ([{"name": "a", "overrides": "planner=pfs"}], "bench.variants[0].overrides"),
    ([{"name": "a", "colour": "red"}], "bench.variants[0].colour: unknown key"),
    ([{"name": "a", "reference": {"flat": {"success": 1.5}}}], "bench.variants[0].reference.flat.success"),
    ([{"name": "a", "reference": {"flat": {"speed": 1}}}], "bench.variants[0].reference.flat.speed"),
    ([], "non-empty list"),
])
def test_a_bad_variant_list_names_the_field(raw, words):
    with pytest.raises(InputError, match=words.replace("[", r"\[").replace("]", r"\]")):
        parse_variants(raw)


def test_choosing_variants_needs_an_experiment_that_lists_them():
    with pytest.raises(InputError, match="lists no variants"):
        parse_args(["scenes=[flat]", "bench.select=[pfs_only]"])
    with pytest.raises(InputError, match="unknown variant 'rrt'"):
        parse_args(["experiment=ch5_segmentation", "bench.select=rrt"])


def _segment(start, end, planned_by, method="pfs"):
    return {"start": start, "end": end, "mode": "feet", "method": method, "planned_by": planned_by}


def test_segments_are_counted_by_who_planned_them_without_the_bridges():
    block = {"poses": [[0.15 * i, 0.0, 0.0] for i in range(9)], "modes": ["feet"] * 8, "traversability": [0.1] * 8,
             "segments": [_segment(0, 2, "pfs"), _segment(2, 4, "ra", "ra"), _segment(4, 4, "pfs_bridge"),
                          _segment(4, 6, "ra", "ra"), _segment(6, 8, "pfs_fallback", "ra")]}
    assert segment_counts({"guiding_path": block}) == {"pfs": 2, "ra": 2, "total": 4, "bridges": 1, "fallbacks": 1}
    assert segment_counts({"status": "success"}) == {"pfs": 1, "ra": 0, "total": 1, "bridges": 0, "fallbacks": 0}


def test_rows_average_the_successful_runs_beside_the_reference():
    (variant,) = parse_variants([{"name": "framework_max", "overrides": ["planner=segmented"],
                                  "reference": {"two_corridor": {"success": 42, "runs": 50, "pfs": 2.78, "ra": 2.93,
                                                                 "total": 5.71, "time_s": 152.95}}}])

    def run(success, pfs, ra, time_s):
        return {"scene": "two_corridor", "variant": "framework_max", "success": success, "time_to_first_s": time_s,
                "segments": {"pfs": pfs, "ra": ra, "total": pfs + ra, "bridges": 0, "fallbacks": 0}}

    records = [run(True, 2, 3, 10.0), run(True, 4, 1, 20.0), run(False, 9, 9, 99.0),
               {**run(True, 1, 1, 1.0), "variant": "other"}]
    (row,) = variant_rows(records, [variant], ["two_corridor", "two_staircase"])
    assert (row["successes"], row["runs"], row["pfs"], row["ra"], row["total"], row["time_s"]) == (2, 3, 3.0, 2.0,
                                                                                                 5.0, 15.0)
    line = variant_markdown([row]).splitlines()[2]
    assert line == ("| two_corridor | framework_max | 2/3 | 3.00/2.00/5.00 | 15.00 | 42/50 | 2.78/2.93/5.71 "
                    "| 152.95 |")


def test_one_bench_command_runs_each_variant_and_prints_the_table(tmp_path, capsys):
    out_dir = tmp_path / "bench"
    code = run_bench(["experiment=ch5_segmentation", "bench.select=[pfs_only,seg_pfs]", "scenes=[flat]", "seeds=1",
                      "time_limit=2", "search.stop_at_first=true", "keep_plans=true", f"out_dir={out_dir}",
                      "warmup=false"])
    assert code == 0
    results = json.loads((out_dir / "results.json").read_text())
    assert [(r["variant"], r["scene"], r["seed"]) for r in results["runs"]] == [("pfs_only", "flat", 0),
                                                                                  ("seg_pfs", "flat", 0)]
    assert set(results["scenes"]) == {"flat · pfs_only", "flat · seg_pfs"}
    assert [v["name"] for v in results["bench"]["variants"]] == ["pfs_only", "seg_pfs"]
    assert results["config"]["planner"]["name"] == "pfs"   # the first variant's composed config
    plans = {p.name: json.loads(p.read_text()) for p in (out_dir / "plans").iterdir()}
    assert set(plans) == {"pfs_only-flat-0.json", "seg_pfs-flat-0.json"}
    assert plans["pfs_only-flat-0.json"]["config"]["planner"]["name"] == "pfs"
    segmented = plans["seg_pfs-flat-0.json"]
    assert segmented["config"]["planner"]["name"] == "segmented"
    assert segmented["config"]["planner"]["ra_planner"] is None
    assert "guiding_path" in segmented
    rows = {row["variant"]: row for row in results["variants_table"]}
    assert rows["pfs_only"]["runs"] == 1 and rows["seg_pfs"]["runs"] == 1
    for r in results["runs"]:
        if r["success"]:
            assert r["segments"]["total"] >= 1
    printed = capsys.readouterr().out
    assert "| flat | pfs_only |" in printed and "| flat | seg_pfs |" in printed
    assert "## Variants" in (out_dir / "results.md").read_text()
