"""Overhead of the plugin machinery: planner built through the registry vs. constructed directly.

Both planners run the same deterministic workload (a fixed number of expansions
on the same scene), alternately, in one process; the report is the ratio of
median planning times. Target: within 2 %.

    python benchmarks/bench_registry_overhead.py [--scene rubble_corridor] [--expansions 300] [--repeats 7]
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time

from clamber.builtin.pfs import Pfs
from clamber.builtin.transition import ContactProjection
from clamber.app.cli import compose
from clamber.app.compose import build_planner, load_env, robot_of
from clamber.interfaces import PlanningContext, SearchLimits
from clamber.search import AnaStar
from clamber.builtin.distance.cost import DistanceCost
from clamber.builtin.distance.euclidean import Euclidean
from clamber.builtin.quasistatic.checker import QuasiStatic


def direct_planner(environment, robot, seed: int) -> Pfs:  # type: ignore[no-untyped-def]
    context = PlanningContext(environment, robot, seed)
    return Pfs(Pfs.Config(), context, search=AnaStar(AnaStar.Config(), context),
               transition=ContactProjection(ContactProjection.Config(), context),
               feasibility=[QuasiStatic(QuasiStatic.Config(), context)],
               edge_cost=[DistanceCost(DistanceCost.Config(), context)],
               heuristic=Euclidean(Euclidean.Config(), context))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scene", default="rubble_corridor")
    parser.add_argument("--expansions", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    cfg, registry = compose([f"env={args.scene}"])
    environment, robot = load_env(args.scene), robot_of(cfg)
    times: dict[str, list[float]] = {"registry": [], "direct": []}
    counts: dict[str, set[int]] = {"registry": set(), "direct": set()}
    for repeat in range(args.repeats):
        for kind in ("registry", "direct") if repeat % 2 == 0 else ("direct", "registry"):
            started = time.perf_counter()
            planner = (build_planner(cfg, registry, environment, robot) if kind == "registry"
                       else direct_planner(environment, robot, int(cfg.seed)))
            outcome = planner.plan(SearchLimits(time_limit=600.0, max_expansions=args.expansions))
            times[kind].append(time.perf_counter() - started)
            counts[kind].add(outcome.stats["generated"])
            print(f"{kind:8s} {times[kind][-1]:.3f} s", file=sys.stderr)
    median = {k: statistics.median(v) for k, v in times.items()}
    report = {"scene": args.scene, "expansions": args.expansions, "repeats": args.repeats,
              "median_s": median, "ratio_registry_over_direct": median["registry"] / median["direct"],
              "same_work": counts["registry"] == counts["direct"],
              "machine": {"platform": platform.platform(), "python": platform.python_version()}}
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
