"""``clamber library build|add|cluster|info|export``: make, grow, cluster, inspect and unpack a library file.

Exit status 0 on success; bad input (a missing, corrupt, foreign-robot or
newer-format library, an unreadable plan file, a bad option) is one line
``clamber: error: ...`` naming the file or key, exit 2.
"""
from __future__ import annotations

import glob
import json
import statistics
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

from clamber.app.arguments import Option, parse_arguments
from clamber.errors import InputError

from clamber_library.cluster import D_MAX, D_MIN, METHODS

USAGE = ("usage: clamber library build out=LIB.sqlite plans=DIR|GLOB [robot=talos] | add LIB PLAN.json... | "
         "cluster LIB [method=complete|kmeans] [d_max=0.5] | info LIB | export LIB out=DIR")

_METHOD = Option(METHODS[0], str, choices=METHODS, help="clustering method (§4.4.2)")
_D_MAX = Option(D_MAX, float, gt=0, help="largest cluster diameter (m)")
_D_MIN = Option(D_MIN, float, ge=0, help="Alg. 2's novelty threshold (m)")


def _plan_files(pattern: str) -> list[Path]:
    path = Path(pattern)
    files = sorted(path.glob("*.json")) if path.is_dir() else sorted(Path(p) for p in glob.glob(pattern))
    if not files:
        raise InputError(f"library build: plans={pattern!r} matches no plan file")
    return files


def _add_files(store: Any, files: Sequence[Path], d_min: float, skip_failed: bool) -> tuple[int, int, int]:
    """Add each plan file (Alg. 2): counts of plans read, added and skipped (not ``success``)."""
    from clamber.formats.plan_reader import load_plan_document

    from clamber_library.planfiles import plan_from_document

    read = added = skipped = 0
    for path in files:
        document = load_plan_document(path)
        if skip_failed and document.get("status") != "success":
            skipped += 1
            continue
        read += 1
        added += store.add(plan_from_document(document, str(path)), d_min) is not None
    return read, added, skipped


def build_main(argv: Sequence[str]) -> int:
    """``clamber library build out=LIB.sqlite plans=DIR|GLOB``: a library from plan files (appends to LIB)."""
    from clamber.formats.plan import check_writable

    from clamber_library.store import PlanStore

    args = parse_arguments(argv, {"out": Option(None, str, help="the library file"),
                                  "plans": Option(None, str, help="a folder of plan files or a glob"),
                                  "robot": Option("talos", str), "d_min": _D_MIN, "method": _METHOD,
                                  "d_max": _D_MAX}, "library build", usage=USAGE)
    options = args.options
    if options["out"] is None or options["plans"] is None:
        raise InputError("library build: out= and plans= are required")
    files = _plan_files(options["plans"])
    out = check_writable(options["out"], "out")
    store = PlanStore(out, robot=options["robot"], create=True)
    try:
        read, added, skipped = _add_files(store, files, options["d_min"], skip_failed=True)
        clusters = store.recluster(options["method"], options["d_max"])
        print(f"clamber: library build: {read} plans read ({skipped} not success skipped), {added} novel added; "
              f"{len(store)} plans in {len(clusters)} clusters -> {out}", file=sys.stderr)
    finally:
        store.close()
    return 0


def _open(argv: Sequence[str], command: str, options: dict[str, Option], positional: Any = 1) -> tuple[Any, Any]:
    from clamber_library.store import PlanStore

    args = parse_arguments(argv, options, f"library {command}", positional=positional, usage=USAGE)
    return PlanStore(args.positional[0]), args


def add_main(argv: Sequence[str]) -> int:
    """``clamber library add LIB PLAN.json...``: add the novel plans (Alg. 2) and recluster."""
    plain = [token for token in argv if "=" not in token]
    store, args = _open(argv, "add", {"d_min": _D_MIN, "method": _METHOD, "d_max": _D_MAX},
                        positional=range(2, len(plain) + 2))
    try:
        files = [Path(p) for p in args.positional[1:]]
        read, added, _ = _add_files(store, files, args.options["d_min"], skip_failed=False)
        clusters = store.recluster(args.options["method"], args.options["d_max"])
        print(f"clamber: library add: {added} of {read} plans novel; {len(store)} plans in {len(clusters)} clusters "
              f"-> {store.path}", file=sys.stderr)
    finally:
        store.close()
    return 0


def cluster_main(argv: Sequence[str]) -> int:
    """``clamber library cluster LIB [method=complete|kmeans] [d_max=0.5]``: recompute the cluster table."""
    store, args = _open(argv, "cluster", {"method": _METHOD, "d_max": _D_MAX})
    try:
        clusters = store.recluster(args.options["method"], args.options["d_max"])
        largest = max((c.diameter for c in clusters), default=0.0)
        print(f"clamber: library cluster: {len(store)} plans in {len(clusters)} clusters ({args.options['method']}, "
              f"largest diameter {largest:.3f} ≤ {args.options['d_max']:g}) -> {store.path}", file=sys.stderr)
    finally:
        store.close()
    return 0


def _planner_name(provenance: dict[str, Any]) -> str:
    planner = (provenance.get("config") or {}).get("planner")
    return str(planner.get("name", "?") if isinstance(planner, dict) else planner)


def library_summary(store: Any) -> dict[str, Any]:
    """What ``clamber library info`` prints: size, robot, format, clusters and a provenance summary."""
    rows = store.connection.execute("SELECT provenance FROM plans ORDER BY id").fetchall()
    provenance = [json.loads(row[0]) for row in rows]
    method = store.connection.execute("SELECT value FROM meta WHERE key = 'cluster_method'").fetchone()
    clusters = store.clusters(method[0] if method else METHODS[0])
    times = [p["planning_time_s"] for p in provenance if isinstance(p.get("planning_time_s"), (int, float))]
    seeds = [p["seed"] for p in provenance if isinstance(p.get("seed"), int)]
    planners = sorted({_planner_name(p) for p in provenance})
    return {
        "file": str(store.path), "format": store.meta["format"], "robot": store.robot, "plans": len(store),
        "clusters": len(clusters), "clustering": method[0] if method else METHODS[0],
        "cluster_sizes": sorted((len(c.members) for c in clusters), reverse=True),
        "largest_diameter": max((c.diameter for c in clusters), default=0.0),
        "environments": len({(p.get("environment") or {}).get("sha256") for p in provenance}),
        "seeds": [min(seeds), max(seeds)] if seeds else None,
        "planners": planners,
        "planning_time_s": {"median": statistics.median(times), "max": max(times)} if times else None,
        "contacts": {"median": statistics.median(len(s) for s in store.sequences)} if store.sequences else None,
    }


def info_main(argv: Sequence[str]) -> int:
    """``clamber library info LIB``: size, clusters, diameters, robot and provenance, as JSON on stdout."""
    store, _ = _open(argv, "info", {})
    try:
        print(json.dumps(library_summary(store), indent=1))
    finally:
        store.close()
    return 0


def export_main(argv: Sequence[str]) -> int:
    """``clamber library export LIB out=DIR``: every stored plan as a plan file ``DIR/plan_<id>.json``."""
    from clamber.formats.plan import write_json_atomic
    from clamber.model.robot import load_robot

    from clamber_library.planfiles import plan_to_document

    store, args = _open(argv, "export", {"out": Option(None, str, help="the folder to write")})
    try:
        if args.options["out"] is None:
            raise InputError("library export: out=DIR is required")
        folder = Path(args.options["out"])
        if not folder.parent.is_dir():
            raise InputError(f"library export: out={folder}: folder {folder.parent} does not exist")
        folder.mkdir(exist_ok=True)
        robot = load_robot(store.robot).to_document()
        for plan_id in store.ids:
            plan, _ = store.plan(plan_id)
            environment = store.environment_document((plan.provenance.get("environment") or {}).get("sha256"))
            document = plan_to_document(plan, robot, environment, message=f"plan {plan_id} of {store.path.name}")
            write_json_atomic(document, folder / f"plan_{plan_id:06d}.json")
        print(f"clamber: library export: {len(store)} plans -> {folder}", file=sys.stderr)
    finally:
        store.close()
    return 0


COMMANDS: dict[str, Callable[[Sequence[str]], int]] = {
    "build": build_main, "add": add_main, "cluster": cluster_main, "info": info_main, "export": export_main}


def library_main(argv: Sequence[str]) -> int:
    """``clamber library build|add|cluster|info|export ...``: the plan library file (Ch. IV)."""
    if not argv or argv[0] not in COMMANDS:
        raise InputError(f"library: expected one of {list(COMMANDS)}" + (f", got {argv[0]!r}" if argv else "")
                         + f"; {USAGE}")
    return COMMANDS[argv[0]](list(argv[1:]))


__all__ = ["COMMANDS", "USAGE", "library_main", "library_summary"]
