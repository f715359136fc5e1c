"""Where an expansion's time goes, from a cProfile of a ``clamber plan`` (benchmarks/bench_search.py --profile).

An expansion of PFS (Ch. III, Alg. 1) is candidate generation, the feasibility checks, the edge cost and
the heuristic of the new children; the rest of the search call (frontier, keys, goal test, edge records)
is the search's overhead. The stages are found by the interface methods every revision has, through the
call graph cProfile records, so a revision that restructures its internals is still split the same way.
"""
from __future__ import annotations

import os
import pstats
from pathlib import Path
from typing import Any

CHECK_LABELS = {"_footprint": "footprint check", "_reach": "reach check", "_collision": "collision check",
                "_balance": "balance check"}


def _named(stats: dict, name: str, path_end: str) -> list[tuple]:
    return [k for k in stats if k[2] == name and k[0].replace(os.sep, "/").endswith(path_end)]


def _callees(stats: dict, callers: list[tuple]) -> dict[str, float]:
    """Cumulative seconds of every function when called from one of ``callers``, by function name."""
    out: dict[str, float] = {}
    for key, (_, _, _, _, by_caller) in stats.items():
        for caller in callers:
            if caller in by_caller:
                out[key[2]] = out.get(key[2], 0.0) + by_caller[caller][3]
    return out


def stage_shares(profile: Path, expansions: int, root: Path) -> dict[str, Any]:
    """Split the profiled search into the stages of an expansion, in ms per expansion.

    The search (``SearchAlgorithm.search``) calls ``ContactGraph.expand`` — candidate generation
    (``TransitionModel.candidates``), the checkers (``reject``: each quasi-static test in turn), the edge
    cost (``EdgeCost.terms``) — and ``ContactGraph.heuristic``; everything else of the search (frontier,
    keys, goal test, edge records) is its overhead.
    """
    stats = pstats.Stats(str(profile)).stats  # type: ignore[attr-defined]
    search = sum(stats[k][3] for k in _named(stats, "search", "clamber/search/base.py"))
    expand = _callees(stats, _named(stats, "expand", "clamber/builtin/pfs.py"))
    rejects = [k for k in stats if k[2] == "reject" and any(c[2] == "feasible" for c in stats[k][4])]
    checks = _callees(stats, rejects)
    reject_total = sum(stats[k][3] for k in rejects)
    stages = {"candidate generation": expand.get("candidates", 0.0)}
    for name, seconds in sorted(checks.items(), key=lambda kv: -kv[1]):
        if seconds > 0.01 * reject_total:
            stages[CHECK_LABELS.get(name, f"check: {name}")] = seconds
    stages["checks: other"] = reject_total - sum(v for k, v in stages.items() if k != "candidate generation")
    stages["edge cost"] = expand.get("terms", 0.0)
    stages["heuristic"] = sum(stats[k][3] for k in _named(stats, "heuristic", "clamber/builtin/pfs.py"))
    stages["search overhead"] = search - sum(stages.values())
    reached = _reached(stats, _named(stats, "search", "clamber/search/base.py"))
    top = sorted(reached, key=lambda k: -stats[k][2])[:12]
    return {"expansions": expansions, "search_ms_per_expansion": 1e3 * search / expansions,
            "stages_ms": {k: 1e3 * v / expansions for k, v in stages.items()},
            "top": [(f"{_short(k[0], root)}:{k[1]}({k[2]})", 1e3 * stats[k][2] / expansions, stats[k][1])
                    for k in top]}


def _reached(stats: dict, roots: list[tuple]) -> set[tuple]:
    """The functions called, directly or not, from ``roots`` (the search): imports and set-up left out."""
    callees: dict[tuple, list[tuple]] = {}
    for key, value in stats.items():
        for caller in value[4]:
            callees.setdefault(caller, []).append(key)
    seen, todo = set(roots), list(roots)
    while todo:
        for callee in callees.get(todo.pop(), []):
            if callee not in seen:
                seen.add(callee)
                todo.append(callee)
    return seen


def _short(path: str, root: Path) -> str:
    if path.startswith(str(root)):
        return path[len(str(root)) + 1:]
    parts = Path(path).parts
    return "/".join(parts[parts.index("site-packages") + 1:]) if "site-packages" in parts else path


def profile_markdown(profile: dict[str, Any]) -> list[str]:
    base, cur = profile["baseline"], profile["current"]
    lines = ["", f"Profile (cProfile) of {base['expansions']} expansions on {profile['scene']} seed "
             f"{profile['seed']}: search {base['search_ms_per_expansion']:.2f} ms per expansion (baseline), "
             f"{cur['search_ms_per_expansion']:.2f} ms (current), profiler overhead included.", "",
             "| stage | baseline ms/exp | share | current ms/exp | share |", "|---|---:|---:|---:|---:|"]
    for stage in dict.fromkeys([*base["stages_ms"], *cur["stages_ms"]]):
        cells = []
        for side in (base, cur):
            ms = side["stages_ms"].get(stage)
            cells += ["–", "–"] if ms is None else [f"{ms:.3f}", f"{100 * ms / side['search_ms_per_expansion']:.0f} %"]
        lines.append(f"| {stage} | " + " | ".join(cells) + " |")
    for label, side in (("baseline", base), ("current", cur)):
        lines += ["", f"Top functions by own time ({label}, ms per expansion, calls):", ""]
        lines += [f"- `{name}` {ms:.3f} ms, {calls} calls" for name, ms, calls in side["top"]]
    return lines
