#!/usr/bin/env python
"""The quasi-static checker's stages on recorded expansions: per-stage time and verdict identity (issue 10).

``record`` plans ``max_expansions=N`` on each scene with the default pipeline and stores every batch
the planner hands :meth:`clamber.builtin.quasistatic.QuasiStatic.reject` — the transitions as plain
arrays (end effector, position, rotation, surface of every contact of parent and child, the action) —
with the verdicts the checker gave. ``replay`` rebuilds those transitions, runs a fresh checker on
them (one problem per scene, so support polygons are computed as in planning), times each test
(footprint, reach, collision, balance: seconds per candidate that reached it) and compares every
verdict with the recorded one. ``--baseline REV`` replays in a git worktree of ``REV`` and in this
checkout alternately, ``--repeat`` times, in subprocesses, and prints the medians and ratios::

    .venv/bin/python benchmarks/bench_checks.py record --expansions 300 --out /tmp/checks.pkl
    .venv/bin/python benchmarks/bench_checks.py replay --data /tmp/checks.pkl
    .venv/bin/python benchmarks/bench_checks.py compare --data /tmp/checks.pkl --baseline HEAD --repeat 3

Recording with the baseline's code and replaying with this checkout's is the verdict-identity check.
"""
from __future__ import annotations

import argparse
import inspect
import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("rubble_corridor", "rubble_field", "two_corridor")


def _plain_stance(stance: Any) -> list[tuple]:
    return [(c.end_effector, c.position.tolist(), c.rotation.tolist(), int(c.surface)) for c in stance]


def _plain(t: Any) -> tuple:
    return (_plain_stance(t.parent.stance), t.parent.last_moved, t.action.end_effector, t.action.type.value,
            _plain_stance(t.child.stance), t.child.last_moved)


def record(scenes: list[str], expansions: int, seeds: list[int], out: str) -> None:
    """Plan each scene and seed for ``expansions`` expansions, storing every checked batch and its verdicts.

    A scene planned with several seeds is stored as ``SCENE@SEED`` for the seeds after the first.
    """
    from clamber.app.cli import compose, run_plan
    from clamber.builtin.quasistatic.checker import QuasiStatic

    data: dict[str, list] = {}
    original = QuasiStatic.reject
    for scene, seed in [(scene, seed) for scene in scenes for seed in seeds]:
        batches: list = []

        def reject(self, transitions, _batches=batches):  # type: ignore[no-untyped-def]
            verdicts = original(self, transitions)
            _batches.append(([_plain(t) for t in transitions], list(verdicts)))
            return verdicts

        QuasiStatic.reject = reject  # type: ignore[method-assign]
        try:
            with tempfile.TemporaryDirectory() as tmp:
                cfg, registry = compose([f"env={scene}", f"seed={seed}", f"max_expansions={expansions}",
                                         "time_limit=600", f"out={tmp}/plan.json", "plot=null", "progress=false"])
                run_plan(cfg, registry, quiet=True)
        finally:
            QuasiStatic.reject = original  # type: ignore[method-assign]
        name = scene if seed == seeds[0] else f"{scene}@{seed}"
        data[name] = batches
        print(f"{name}: {len(batches)} batches, {sum(len(b) for b, _ in batches)} candidates", file=sys.stderr)
    with open(out, "wb") as f:
        pickle.dump({"seed": seeds[0], "expansions": expansions, "scenes": data}, f)


def _rebuild(plain: tuple, memo: dict) -> Any:
    """A transition from its plain form; contacts and parent states are shared as in planning (``memo``)."""
    import numpy as np

    from clamber.model.types import Action, ActionType, Contact, Stance, State, Transition

    def contact(ee: str, p: list, r: list, s: int) -> Any:
        key = (ee, tuple(p), tuple(map(tuple, r)), s)
        if key not in memo:
            memo[key] = Contact(ee, np.array(p), np.array(r), s)
        return memo[key]

    def state(contacts: list[tuple], moved: str | None) -> Any:
        return State(Stance({ee: contact(ee, p, r, s) for ee, p, r, s in contacts}), moved)

    parent, parent_moved, ee, kind, child, child_moved = plain
    key = ("state", repr(parent), parent_moved)
    if key not in memo:
        memo[key] = state(parent, parent_moved)
    return Transition(memo[key], Action(ee, ActionType(kind)), state(child, child_moved))


def replay(path: str, edges: int = 4) -> dict[str, Any]:
    """Replay the recorded batches through a fresh checker per scene: per-stage times and verdict mismatches.

    ``edges`` is the friction-pyramid generator count of the balance test's support polygons,
    whatever the context's default (the 4- against 8-edge question of issue 10, target 2).
    """
    from clamber.app.cli import compose
    from clamber.app.compose import load_env, robot_of
    from clamber.builtin.quasistatic.checker import QuasiStatic
    from clamber.interfaces import PlanningContext

    with open(path, "rb") as f:
        data = pickle.load(f)
    report: dict[str, Any] = {"scenes": {}}
    for name, batches in data["scenes"].items():
        scene, _, seed_text = name.partition("@")
        seed = int(seed_text) if seed_text else data["seed"]
        cfg, registry = compose([f"env={scene}", f"seed={seed}"])
        environment = load_env(scene, seed)
        context = PlanningContext(environment, robot_of(cfg), seed)
        from clamber.physics.statics import SupportPolygons

        if "edges" in inspect.signature(SupportPolygons).parameters:     # the same pyramid on both revisions
            context.__dict__["support_polygons"] = SupportPolygons(environment, context.robot, edges=edges)
        checker = QuasiStatic(registry.make_config("feasibility", cfg.feasibility.quasistatic), context)
        spent = {reason: 0.0 for reason, _ in checker.tests}
        entered = {reason: 0 for reason, _ in checker.tests}
        for reason, test in list(checker.tests):
            def timed(batch, _test=test, _reason=reason):  # type: ignore[no-untyped-def]
                start = time.perf_counter()
                result = _test(batch)
                spent[_reason] += time.perf_counter() - start
                entered[_reason] += len(batch)
                return result
            checker.tests[[r for r, _ in checker.tests].index(reason)] = (reason, timed)
        memo: dict = {}
        transitions = [[_rebuild(p, memo) for p in plain] for plain, _ in batches]
        mismatches, total = [], 0
        start = time.perf_counter()
        verdicts = [checker.reject(batch) for batch in transitions]
        elapsed = time.perf_counter() - start
        for b, ((_, expected), got) in enumerate(zip(batches, verdicts)):
            total += len(expected)
            for i, (e, g) in enumerate(zip(expected, got)):
                if e != g:
                    mismatches.append((b, i, e, g))
        report["scenes"][name] = {
            "batches": len(batches), "candidates": total, "mismatches": len(mismatches),
            "first_mismatches": mismatches[:10],
            "verdicts": {str(v): sum(1 for _, vs in batches for x in vs if x == v)
                         for v in ("footprint", "reach", "collision", "balance", None)},
            "replayed_verdicts": {str(v): sum(1 for vs in verdicts for x in vs if x == v)
                                  for v in ("footprint", "reach", "collision", "balance", None)},
            "reject_us_per_candidate": 1e6 * elapsed / max(total, 1),
            "stage_us_per_candidate_entering": {r: 1e6 * spent[r] / max(entered[r], 1) for r in spent},
            "stage_us_per_expansion": {r: 1e6 * spent[r] / max(len(batches), 1) for r in spent},
            "entered": entered,
        }
    return report


def _worktree(rev: str, where: Path) -> Path:
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(where), rev],
                   check=True, capture_output=True)
    return where


def compare(path: str, baseline: str, repeat: int) -> dict[str, Any]:
    """Replay in a worktree of ``baseline`` and in this checkout alternately; medians and ratios."""
    python = str(ROOT / ".venv" / "bin" / "python")
    results: dict[str, list] = {"baseline": [], "current": []}
    with tempfile.TemporaryDirectory() as tmp:
        base = _worktree(baseline, Path(tmp) / "base")
        try:
            for _ in range(repeat):
                for label, tree in (("baseline", base), ("current", ROOT)):
                    env = {**os.environ, "PYTHONPATH": str(tree / "core"), "CLAMBER_DISABLE_PLUGIN_AUTOLOAD": "1"}
                    out = subprocess.run([python, str(Path(__file__).resolve()), "replay", "--data", path,
                                          "--core", str(tree / "core")],
                                         env=env, check=True, capture_output=True, text=True).stdout
                    results[label].append(json.loads(out))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)
    summary: dict[str, Any] = {"baseline": baseline, "repeat": repeat, "load_average": os.getloadavg(), "scenes": {}}
    for scene in results["current"][0]["scenes"]:
        row: dict[str, Any] = {}
        for label in ("baseline", "current"):
            runs = [r["scenes"][scene] for r in results[label]]
            row[label] = {
                "mismatches": [r["mismatches"] for r in runs],
                "reject_us_per_candidate": statistics.median(r["reject_us_per_candidate"] for r in runs),
                "stage_us_per_expansion": {s: round(statistics.median(r["stage_us_per_expansion"][s] for r in runs), 1)
                                           for s in runs[0]["stage_us_per_expansion"]},
                "stage_us_per_candidate_entering": {
                    s: round(statistics.median(r["stage_us_per_candidate_entering"][s] for r in runs), 2)
                    for s in runs[0]["stage_us_per_candidate_entering"]},
            }
        row["candidates"] = results["current"][0]["scenes"][scene]["candidates"]
        row["verdicts"] = results["current"][0]["scenes"][scene]["verdicts"]
        row["ratio_reject"] = round(row["baseline"]["reject_us_per_candidate"] / row["current"]["reject_us_per_candidate"], 2)
        row["ratio_stage"] = {s: round(row["baseline"]["stage_us_per_expansion"][s]
                                       / max(row["current"]["stage_us_per_expansion"][s], 1e-9), 2)
                              for s in row["current"]["stage_us_per_expansion"]}
        summary["scenes"][scene] = row
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("mode", choices=("record", "replay", "compare"))
    parser.add_argument("--data", default="/tmp/clamber_checks.pkl")
    parser.add_argument("--out", default=None, help="record: where to store the batches (default --data)")
    parser.add_argument("--expansions", type=int, default=300)
    parser.add_argument("--seeds", type=int, nargs="*", default=[0])
    parser.add_argument("--edges", type=int, default=4, help="replay: friction-pyramid generators of the balance test")
    parser.add_argument("--scenes", nargs="*", default=list(SCENES))
    parser.add_argument("--baseline", default="HEAD")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--core", default=None, help="replay: the core/ this process must import clamber from")
    args = parser.parse_args()
    if args.core:
        sys.path.insert(0, args.core)
        import clamber

        assert Path(clamber.__file__).resolve().is_relative_to(Path(args.core).resolve()), clamber.__file__
    if args.mode == "record":
        record(args.scenes, args.expansions, args.seeds, args.out or args.data)
    elif args.mode == "replay":
        print(json.dumps(replay(args.data, args.edges), indent=2))
    else:
        print(json.dumps(compare(args.data, args.baseline, args.repeat), indent=2))


if __name__ == "__main__":
    main()
