"""Planning speed of this checkout against a baseline revision, with the same verdicts (issue 10, target 1).

``python benchmarks/bench_search.py --baseline REV`` makes a git worktree of ``REV`` (in a temporary
directory, removed afterwards) and runs the default quasi-static pipeline of Ch. III — PFS, ANA*, the
Euclidean heuristic, the distance edge cost and the quasi-static checker — as ``clamber plan env=SCENE
seed=S time_limit=T`` for this checkout and for ``REV`` *alternately*, each run in its own subprocess
with that revision's ``core/`` and ``plugins/`` first on ``PYTHONPATH`` and plugin autoloading off, so
that neither sees the other's code (every ``clamber*`` module a run imported is checked to come from its
own tree). Each pair of adjacent runs gives one ratio; the medians over repeats are reported.

Modes
-----
default
    Same time budget: expansions/s and candidates checked/s (``stats.expansions``, ``stats.candidates``
    over ``stats.planning_time_s``), the status, the first anytime solution (cost, and its stances from
    one extra ``search.stop_at_first=true`` run per revision) and the final plan. With the search order
    unchanged the first solution must be the same plan, and the slower revision's sequence of improving
    costs a prefix of the faster one's.
``--fixed-expansions N``
    Same work: ``max_expansions=N`` and no time limit to speak of; wall time per expansion, and the plans
    must be identical (same stances, same cost, same improving solutions) where the search order is
    unchanged. This is the cleanest ratio.
``--profile N``
    cProfile of N expansions on ``rubble_corridor`` (seed 0) for both revisions: the share of each stage
    of an expansion (candidate generation, each quasi-static test, edge cost, heuristic, search
    overhead). cProfile's per-call overhead inflates call-heavy code; shares, not absolute times, are the
    point.

Both revisions plan the same environment: this checkout's builtin scene (``clamber.scenes.scene_document``,
written once per scene and seed into the work folder) given as ``env=FILE``, so a scene generator changed
since the baseline (two_corridor, session 6) does not change what is compared.

Every plan either revision produces is re-checked by this checkout's independent validator
(:func:`clamber.validate.validate_plan`); failures are listed.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "benchmarks") not in sys.path:
    sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_search_plans import costs, describe, is_prefix, same_cost  # noqa: E402
from bench_search_profile import profile_markdown, stage_shares  # noqa: E402

SCENES = ("rubble_corridor", "two_corridor", "rubble_field")

#: run in each subprocess: the revision's own CLI, optionally under cProfile, then which files it imported
DRIVER = r"""
import importlib, json, sys, time
cli_module, meta, profile, *args = sys.argv[1:]
cli = importlib.import_module(cli_module)
import clamber.search.base as base
clock, graph_search = {}, getattr(base, "GraphSearch", None)
if graph_search is not None and "search" in vars(graph_search):  # the search's CPU time: fair on a shared machine
    inner = graph_search.search
    def search(self, *a, **k):
        cpu = time.process_time()
        try:
            return inner(self, *a, **k)
        finally:
            clock["cpu_s"] = clock.get("cpu_s", 0.0) + time.process_time() - cpu
    graph_search.search = search
if profile:
    import cProfile
    profiler = cProfile.Profile()
    rc = profiler.runcall(cli.main, args)
    profiler.dump_stats(profile)
else:
    rc = cli.main(args)
modules = {name: getattr(m, "__file__", None) for name, m in list(sys.modules.items())
           if name.split(".")[0].startswith("clamber")}
with open(meta, "w") as f:
    json.dump({"rc": rc, "modules": modules, "search_cpu_s": clock.get("cpu_s")}, f)
"""


@dataclass
class Revision:
    """One side of the comparison: a source tree and the git revision it holds."""

    label: str  # "baseline" or "current"
    name: str   # short sha, "+worktree" when it is this checkout with uncommitted changes
    root: Path

    @property
    def cli_module(self) -> str:
        """``clamber.app.cli`` since the core was grouped by concern, ``clamber.cli`` before."""
        return "clamber.app.cli" if (self.root / "core/clamber/app/cli.py").exists() else "clamber.cli"

    def environment(self) -> dict[str, str]:
        env = dict(os.environ)
        paths = [str(self.root / sub) for sub in ("core", "plugins") if (self.root / sub).is_dir()]
        env["PYTHONPATH"] = os.pathsep.join(paths)
        env["CLAMBER_DISABLE_PLUGIN_AUTOLOAD"] = "1"
        return env


def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


@contextlib.contextmanager
def worktree(rev: str, label: str) -> Iterator[Revision]:
    """A detached git worktree of ``rev`` in a temporary directory, removed on exit."""
    try:
        sha = git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}")
    except subprocess.CalledProcessError:
        raise SystemExit(f"bench_search: error: unknown revision {rev!r}") from None
    parent = Path(tempfile.mkdtemp(prefix="clamber-bench-"))
    path = parent / sha[:12]
    git("worktree", "add", "--detach", "--quiet", str(path), sha)
    try:
        yield Revision(label, sha[:7], path)
    finally:
        git("worktree", "remove", "--force", str(path))
        shutil.rmtree(parent, ignore_errors=True)


def checkout_revision() -> Revision:
    """This checkout as it is on disk (uncommitted edits included, and then marked ``+worktree``)."""
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", "core", "plugins")
    return Revision("current", git("rev-parse", "--short=7", "HEAD") + ("+worktree" if dirty else ""), ROOT)


def scene_file(scene: str, seed: int, workdir: Path) -> Path:
    """This checkout's builtin ``scene`` at ``seed`` as an environment file in ``workdir`` (written once)."""
    from clamber.scenes import scene_document

    path = workdir / f"env-{scene}-{seed}.json"
    if not path.exists():
        path.write_text(json.dumps(scene_document(scene, seed), default=float))
    return path


def plan(revision: Revision, scene: str, seed: int, time_limit: float, workdir: Path,
         extra: tuple[str, ...] = (), profile: Path | None = None) -> dict[str, Any]:
    """One ``clamber plan`` of ``revision`` in its own process; the plan document and what was imported."""
    out = workdir / f"{revision.label}-{scene}-{seed}-{time.monotonic_ns()}.json"
    meta = out.with_suffix(".meta.json")
    args = [sys.executable, "-c", DRIVER, revision.cli_module, str(meta), str(profile or ""), "plan",
            f"env={scene_file(scene, seed, workdir)}", f"seed={seed}", f"time_limit={time_limit}", f"out={out}",
            "plot=null", "progress=false", *extra]
    started = time.perf_counter()
    proc = subprocess.run(args, env=revision.environment(), cwd=workdir, capture_output=True, text=True)
    wall = time.perf_counter() - started
    if proc.returncode not in (0, 1) or not meta.exists():
        raise RuntimeError(f"{revision.label} {revision.name} failed on {scene} seed {seed} "
                           f"(exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    record = json.loads(meta.read_text())
    modules = record["modules"]
    foreign = {name: file for name, file in modules.items()
               if file is not None and not Path(file).resolve().is_relative_to(revision.root.resolve())}
    if foreign:
        raise RuntimeError(f"{revision.label} {revision.name} imported code from outside its tree: {foreign}")
    document = json.loads(out.read_text())
    return {"revision": revision.label, "scene": scene, "seed": seed, "wall_s": wall, "document": document,
            "clamber_file": modules["clamber"], "search_cpu_s": record["search_cpu_s"]}


def validation_failures(runs: list[dict[str, Any]]) -> list[str]:
    """This checkout's independent validator on every plan found; one line per failed plan."""
    sys.path.insert(0, str(ROOT / "core"))
    from clamber.validate import validate_plan

    failures = []
    for run in runs:
        if run["document"]["status"] == "success":
            report = validate_plan(run["document"], source=f"{run['revision']} {run['scene']} seed {run['seed']}")
            run["validation"] = "passed" if report.ok else report.summary()
            if not report.ok:
                failures.append(f"{run['revision']} {run['scene']} seed {run['seed']}: {report.summary()}")
    return failures


# --- measuring ----------------------------------------------------------------------------------------

def rates(document: dict[str, Any], cpu_s: float | None) -> dict[str, float]:
    """Counters and rates of one plan: expansions, candidates checked, generated children.

    ``*_per_s`` are over the plan's own clock (``stats.planning_time_s``, wall time); ``cpu_*`` over
    the process CPU time of the search call alone, which other processes on the machine disturb far
    less (the wall-clock rate when a revision's search cannot be timed so).
    """
    stats = document["stats"]
    seconds, expansions = stats["planning_time_s"], stats["expansions"]
    checked = stats.get("candidates", stats["generated"])
    cpu = cpu_s if cpu_s else seconds
    return {"expansions": expansions, "candidates": checked, "generated": stats["generated"],
            "planning_time_s": seconds, "search_cpu_s": cpu, "expansions_per_s": expansions / seconds,
            "candidates_per_s": checked / seconds, "cpu_expansions_per_s": expansions / cpu,
            "cpu_candidates_per_s": checked / cpu,
            "ms_per_expansion": 1e3 * seconds / expansions if expansions else float("nan"),
            "cpu_ms_per_expansion": 1e3 * cpu / expansions if expansions else float("nan")}


def measure(pair: tuple[Revision, Revision], scenes: list[str], seeds: list[int], repeats: int,
            time_limit: float, extra: tuple[str, ...], workdir: Path) -> list[dict[str, Any]]:
    """Every (repeat, scene, seed) once per revision, the two back to back, who goes first alternating."""
    runs = []
    for repeat in range(repeats):
        for j, (scene, seed) in enumerate((sc, s) for sc in scenes for s in seeds):
            order = pair if (repeat + j) % 2 == 0 else pair[::-1]
            for revision in order:
                run = plan(revision, scene, seed, time_limit, workdir, extra)
                run.update(repeat=repeat, **rates(run["document"], run["search_cpu_s"]))
                runs.append(run)
                print(f"[{repeat}] {scene} seed {seed} {revision.label:8s} {run['document']['status']:8s} "
                      f"{run['expansions']:6d} exp {run['expansions_per_s']:8.1f} exp/s "
                      f"{run['candidates_per_s']:9.0f} cand/s ({run['cpu_expansions_per_s']:8.1f} exp/s CPU)",
                      file=sys.stderr, flush=True)
    return runs


def first_solutions(pair: tuple[Revision, Revision], scenes: list[str], seeds: list[int], time_limit: float,
                    workdir: Path) -> list[dict[str, Any]]:
    """One ``search.stop_at_first=true`` run per revision and (scene, seed): the first anytime plan itself."""
    return [dict(plan(revision, scene, seed, time_limit, workdir, ("search.stop_at_first=true",)), repeat=-1)
            for scene in scenes for seed in seeds for revision in pair]


def summarise(runs: list[dict[str, Any]], firsts: list[dict[str, Any]], fixed: bool) -> list[dict[str, Any]]:
    """Per (scene, seed): medians, paired ratios (current/baseline), and the verdict lines."""
    rows = []
    for scene, seed in dict.fromkeys((r["scene"], r["seed"]) for r in runs):
        mine = [r for r in runs if (r["scene"], r["seed"]) == (scene, seed)]
        side = {label: sorted((r for r in mine if r["revision"] == label), key=lambda r: r["repeat"])
                for label in ("baseline", "current")}
        pairs = list(zip(side["baseline"], side["current"]))
        row: dict[str, Any] = {"scene": scene, "seed": seed, **medians(side, pairs)}
        row["status"] = {label: sorted({r["document"]["status"] for r in side[label]}) for label in side}
        base, cur = pairs[-1][0]["document"], pairs[-1][1]["document"]
        verdicts = [describe("final plan", base, cur)]
        row["final_same"] = verdicts[0].startswith("final plan: same plan")
        if fixed:
            row["same_work"] = all((b["expansions"], b["candidates"]) == (c["expansions"], c["candidates"])
                                   for b, c in pairs)
            row["same_costs"] = all(is_prefix(costs(b["document"]), costs(c["document"])) and
                                    len(costs(b["document"])) == len(costs(c["document"])) for b, c in pairs)
            verdicts.append(("same work: " if row["same_work"] else "DIFFERENT work: ") +
                            f"{pairs[-1][0]['expansions']} vs {pairs[-1][1]['expansions']} expansions, "
                            f"{pairs[-1][0]['candidates']} vs {pairs[-1][1]['candidates']} candidates")
            verdicts.append(("same" if row["same_costs"] else "DIFFERENT") + " improving solutions: "
                            f"{len(costs(base))} vs {len(costs(cur))}")
        else:
            ca, cb = costs(base), costs(cur)
            if len(ca) == len(cb) and is_prefix(ca, cb):
                verdicts.append(f"same {len(ca)} improving costs")
            elif is_prefix(ca, cb) or is_prefix(cb, ca):
                few, many = ("baseline", "current") if len(ca) < len(cb) else ("current", "baseline")
                verdicts.append(f"improving costs: {few}'s {min(len(ca), len(cb))} are the first of {many}'s "
                                f"{max(len(ca), len(cb))}")
            else:
                k = next(i for i, (a, b) in enumerate(zip(ca, cb)) if not same_cost(a, b))
                verdicts.append(f"improving costs DIVERGE at solution {k}: {ca[k]:.6f} vs {cb[k]:.6f}")
            first = {r["revision"]: r["document"] for r in firsts if (r["scene"], r["seed"]) == (scene, seed)}
            if first:
                line = describe("first solution", first["baseline"], first["current"])
                row["first_same"] = line.startswith("first solution: same plan") or "both" in line
                verdicts.insert(0, line)
        row["verdicts"] = verdicts
        rows.append(row)
    return rows


def scene_rows(rows: list[dict[str, Any]], runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per scene, over its seeds and repeats: median rates and median paired ratio."""
    out = []
    for scene in dict.fromkeys(r["scene"] for r in rows):
        mine = [r for r in runs if r["scene"] == scene]
        side = {label: [r for r in mine if r["revision"] == label] for label in ("baseline", "current")}
        by_key = {(r["seed"], r["repeat"], r["revision"]): r for r in mine}
        pairs = [(by_key[(s, k, "baseline")], by_key[(s, k, "current")]) for (s, k, lab) in by_key
                 if lab == "baseline"]
        out.append({"scene": scene, **medians(side, pairs)})
    return out


RATES = ("expansions_per_s", "candidates_per_s", "cpu_expansions_per_s", "cpu_candidates_per_s")


def medians(side: dict[str, list[dict[str, Any]]], pairs: list[tuple[dict, dict]]) -> dict[str, float]:
    """Median of each rate per revision, and the median over the pairs of current ÷ baseline."""
    out = {f"{label}_{key}": statistics.median(r[key] for r in side[label])
           for key in (*RATES, "ms_per_expansion", "cpu_ms_per_expansion") for label in side}
    for key in RATES:
        out[key.replace("_per_s", "_ratio")] = statistics.median(c[key] / b[key] for b, c in pairs)
    return out


def profile_pair(pair: tuple[Revision, Revision], scene: str, seed: int, expansions: int,
                 workdir: Path) -> dict[str, Any]:
    out = {}
    for revision in pair:
        target = workdir / f"{revision.label}.prof"
        run = plan(revision, scene, seed, 1e6, workdir, (f"max_expansions={expansions}",), profile=target)
        out[revision.label] = stage_shares(target, run["document"]["stats"]["expansions"], revision.root)
    return out


# --- reporting ----------------------------------------------------------------------------------------

def machine() -> dict[str, Any]:
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor()) if Path("/proc/cpuinfo").exists() else ""
    return {"platform": platform.platform(), "cpu": cpu, "cpu_count": os.cpu_count(),
            "usable_cpus": len(os.sched_getaffinity(0)), "python": platform.python_version()}


def markdown(bench: dict[str, Any], rows: list[dict[str, Any]], scenes: list[dict[str, Any]],
             failures: list[str], profile: dict[str, Any] | None) -> str:
    m = bench["machine"]
    lines = [f"## Planning speed: current {bench['current']} against baseline {bench['baseline']}", "",
             f"`{bench['command']}`", "",
             f"{bench['mode']}; {m['cpu']}, {m['usable_cpus']} of {m['cpu_count']} CPUs, Python {m['python']}; "
             f"load average {bench['load_before']} before, {bench['load_after']} after; "
             f"{bench['started']} – {bench['finished']}", ""]
    if rows:
        if bench["fixed_expansions"] is not None:
            lines += ["| scene | seed | baseline ms/exp | current ms/exp | speed-up | baseline CPU ms/exp "
                      "| current CPU ms/exp | speed-up (CPU) | status (baseline / current) |",
                      "|---|---|---:|---:|---:|---:|---:|---:|---|"]
            cells = [("ms_per_expansion", "{:.2f}", "expansions_ratio"),
                     ("cpu_ms_per_expansion", "{:.2f}", "cpu_expansions_ratio")]
        else:
            lines += ["| scene | seed | baseline exp/s (CPU) | current exp/s (CPU) | ratio | ratio (CPU) "
                      "| baseline cand/s (CPU) | current cand/s (CPU) | ratio | ratio (CPU) "
                      "| status (baseline / current) |",
                      "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
            cells = [("expansions_per_s", "{:.1f}", "expansions_ratio", "cpu_expansions_ratio"),
                     ("candidates_per_s", "{:.0f}", "candidates_ratio", "cpu_candidates_ratio")]

        def line(r: dict[str, Any], seed: str, status: str, bold: str) -> str:
            out = [r["scene"] if not bold else f"**{r['scene']}**", seed]
            for key, fmt, *ratios in cells:
                for label in ("baseline", "current"):
                    value = fmt.format(r[f"{label}_{key}"])
                    out.append(value if key.endswith("expansion") else
                               f"{value} ({fmt.format(r[f'{label}_cpu_{key}'])})")
                out += [f"{bold}{r[ratio]:.2f}×{bold}" for ratio in ratios]
            return "| " + " | ".join([*out, status]) + " |"

        for r in rows:
            lines.append(line(r, str(r["seed"]), f"{'/'.join(r['status']['baseline'])} / "
                                                 f"{'/'.join(r['status']['current'])}", ""))
        lines += [line(s, "all", "", "**") for s in scenes]
        lines += ["", "Ratios are medians of paired runs (current ÷ baseline, the two back to back); rates over the "
                  "plan's clock (wall), ratio (CPU) over the CPU time of the search call.", "",
                  "Verdicts:", ""]
        lines += [f"- {r['scene']} seed {r['seed']}: " + "; ".join(r["verdicts"]) for r in rows]
        checked = bench["plans_validated"]
        lines += ["", f"Validation (this checkout's `clamber.validate.validate_plan`): {checked} plans, "
                  + ("all passed." if not failures else f"{len(failures)} FAILED:"), ""]
        lines += [f"- {f}" for f in failures]
    if profile:
        lines += profile_markdown(profile)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", required=True, help="git revision to compare against (e.g. 25e0e3b)")
    parser.add_argument("--current", help="a git revision instead of this checkout as it is on disk")
    parser.add_argument("--scenes", default=",".join(SCENES))
    parser.add_argument("--seeds", default="0,1")
    parser.add_argument("--time-limit", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--fixed-expansions", type=int, metavar="N", help="max_expansions=N, no time limit")
    parser.add_argument("--profile", type=int, metavar="N", help="profile N expansions on the first scene")
    parser.add_argument("--markdown", type=Path)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    scenes = [s for s in args.scenes.split(",") if s]
    seeds = [int(s) for s in args.seeds.split(",") if s]
    if args.repeats < 1 or not scenes or not seeds or (args.fixed_expansions or 1) < 1 or (args.profile or 1) < 1:
        parser.error("--repeats, --fixed-expansions and --profile must be positive; --scenes, --seeds non-empty")
    fixed = args.fixed_expansions
    mode = (f"profile of {args.profile} expansions" if args.profile else
            f"fixed work: max_expansions={fixed}, {args.repeats} repeats" if fixed else
            f"time limit {args.time_limit:g} s, {args.repeats} repeats")
    bench: dict[str, Any] = {"command": " ".join(["python", "benchmarks/bench_search.py", *sys.argv[1:]]
                                                 if argv is None else ["bench_search.py", *argv]),
                             "mode": mode, "fixed_expansions": fixed, "machine": machine(),
                             "load_before": " ".join(f"{x:.2f}" for x in os.getloadavg()),
                             "started": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())}
    with contextlib.ExitStack() as stack:
        baseline = stack.enter_context(worktree(args.baseline, "baseline"))
        current = (stack.enter_context(worktree(args.current, "current")) if args.current
                   else checkout_revision())
        workdir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="clamber-bench-runs-")))
        pair = (baseline, current)
        bench.update(baseline=baseline.name, current=current.name,
                     trees={"baseline": str(baseline.root), "current": str(current.root)})
        runs, firsts, profile = [], [], None
        if args.profile:
            profile = dict(profile_pair(pair, scenes[0], seeds[0], args.profile, workdir),
                           scene=scenes[0], seed=seeds[0])
        else:
            extra = (f"max_expansions={fixed}",) if fixed else ()
            runs = measure(pair, scenes, seeds, args.repeats, 1e6 if fixed else args.time_limit, extra, workdir)
            if not fixed:
                firsts = first_solutions(pair, scenes, seeds, args.time_limit, workdir)
        bench["code"] = {r["revision"]: r["clamber_file"] for r in runs + firsts}
    failures = validation_failures(runs + firsts)
    bench["plans_validated"] = sum(r["document"]["status"] == "success" for r in runs + firsts)
    rows = summarise(runs, firsts, fixed is not None) if runs else []
    scene_summary = scene_rows(rows, runs) if runs else []
    bench.update(load_after=" ".join(f"{x:.2f}" for x in os.getloadavg()),
                 finished=time.strftime("%H:%M:%S UTC", time.gmtime()))
    text = markdown(bench, rows, scene_summary, failures, profile)
    print(text)
    if args.markdown:
        args.markdown.write_text(text)
    if args.json:
        slim = [{k: v for k, v in r.items() if k != "document"} | {
            "status": r["document"]["status"], "solutions": r["document"].get("solutions", []),
            "stances": len(r["document"].get("stances", []))} for r in runs + firsts]
        args.json.write_text(json.dumps({"bench": bench, "rows": rows, "scenes": scene_summary,
                                         "validation_failures": failures, "profile": profile, "runs": slim},
                                        indent=1, default=str))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
