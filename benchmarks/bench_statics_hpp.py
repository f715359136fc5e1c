#!/usr/bin/env python
"""Compare clamber.physics.statics with hpp-centroidal-dynamics on the stances of bench_statics.py.

hpp-centroidal-dynamics (LAAS, Del Prete et al.) is not a clamber dependency:
its PyPI wheel may pull a pinocchio other than the one clamber pins, so run this
script from a separate virtual environment::

    python -m venv /tmp/hppvenv
    /tmp/hppvenv/bin/pip install hpp-centroidal-dynamics numpy scipy shapely
    .venv/bin/python benchmarks/bench_statics.py --npz /tmp/clamber_statics_stances.npz
    /tmp/hppvenv/bin/python benchmarks/bench_statics_hpp.py --npz /tmp/clamber_statics_stances.npz

The wheel's shared libraries live in ``<site-packages>/cmeel.prefix/lib``; the
script re-executes itself with that on ``LD_LIBRARY_PATH`` when needed. It
imports ``clamber.physics.statics`` from ``core/`` (numpy, scipy and shapely only).

The headline ratio (``ratios_same_run``) sets hpp's ``setNewContacts`` plus check against clamber's
check on ready patches (a :class:`ContactPatch` computes its generators and certificate terms once,
like hpp's contact set); ``ratios_same_run_with_patches`` counts building clamber's patches too.

hpp places a 4-edge pyramid at every contact point with edges along the
diagonals of ``T1 = n × ŷ`` and ``T2 = n × T1``; clamber's pyramids follow the
contact frame's axes. The comparison therefore runs clamber twice: with
patches whose pyramid ``tangent`` reproduces hpp's edges (the like-for-like
agreement), and with the original patches (agreement of the two models).
Prints a JSON summary on stdout.
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np


def _ensure_library_path() -> None:
    libs = glob.glob(os.path.join(sys.prefix, "lib", "python*", "site-packages", "cmeel.prefix", "lib"))
    if not libs:
        return
    current = os.environ.get("LD_LIBRARY_PATH", "")
    if libs[0] in current.split(":"):
        return
    try:
        import hpp_centroidal_dynamics  # noqa: F401
        return
    except ImportError:
        pass
    os.environ["LD_LIBRARY_PATH"] = libs[0] + (":" + current if current else "")
    os.execv(sys.executable, [sys.executable, *sys.argv])


_ensure_library_path()

import hpp_centroidal_dynamics as hpp  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
from clamber.physics.statics import ContactPatch, is_static_equilibrium  # noqa: E402


class _QuietNative:
    """Send file descriptors 1 and 2 to /dev/null inside the block (hpp's C++ debug messages)."""

    def __enter__(self) -> None:
        sys.stdout.flush()
        sys.stderr.flush()
        self._saved = [os.dup(1), os.dup(2)]
        self._null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self._null, 1)
        os.dup2(self._null, 2)

    def __exit__(self, *exc: object) -> None:
        for fd, saved in zip((1, 2), self._saved):
            os.dup2(saved, fd)
            os.close(saved)
        os.close(self._null)


def hpp_tangent(normal: np.ndarray) -> np.ndarray:
    """clamber pyramid axis giving hpp's 4 edges: (T1 + T2)/√2 with T1 = n × ŷ, T2 = n × T1."""
    t1 = np.cross(normal, [0.0, 1.0, 0.0])
    if np.linalg.norm(t1) < 1e-5:
        t1 = np.cross(normal, [1.0, 0.0, 0.0])
    t2 = np.cross(normal, t1)
    t1, t2 = t1 / np.linalg.norm(t1), t2 / np.linalg.norm(t2)
    return (t1 + t2) / math.sqrt(2.0)


def run_lp_method(eq, alg, stances, com_height: float, verdicts: list, robustness: list,
                  t_set: list, t_check: list) -> None:
    """Time ``setNewContacts`` and ``computeEquilibriumRobustness`` on every stance."""
    for corners, normals, _, mu, com in stances:
        com3 = np.array([com[0], com[1], com_height])
        t = time.perf_counter()
        eq.setNewContacts(np.ascontiguousarray(corners), np.ascontiguousarray(normals), mu, alg)
        t_set.append(time.perf_counter() - t)
        t = time.perf_counter()
        status, value = eq.computeEquilibriumRobustness(com3)
        t_check.append(time.perf_counter() - t)
        if status == hpp.LP_status.LP_STATUS_OPTIMAL:
            ok = value >= 0.0
        elif status == hpp.LP_status.LP_STATUS_UNBOUNDED:   # unbounded robustness: the CWC is
            ok, value = True, math.inf                       # all of R^6 (opposing contacts)
        elif status == hpp.LP_status.LP_STATUS_INFEASIBLE:
            ok, value = False, -math.inf
        else:
            ok, value = False, math.nan
        verdicts.append(ok)
        robustness.append(value)


def _version(distribution: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(distribution)
    except PackageNotFoundError:
        return "unknown"


def median_us(times: list[float]) -> float:
    return round(float(np.median(times)) * 1e6, 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--npz", default="/tmp/clamber_statics_stances.npz")
    parser.add_argument("--limit", type=int, default=None, help="use only the first N stances")
    parser.add_argument("--pp-limit", type=int, default=1000,
                        help="stances for the polytope-projection (cdd) method, which is slow to set up")
    args = parser.parse_args()

    with np.load(args.npz) as npz:                      # each npz[...] access decompresses anew
        data = {key: npz[key] for key in npz.files}
    n = len(data["contacts"]) if args.limit is None else min(args.limit, len(data["contacts"]))
    mass = float(data["mass"])
    com_height = 0.9
    stances = []
    for k in range(n):
        count = 4 * int(data["contacts"][k])
        stances.append((data["corners"][k, :count].copy(), data["normals"][k, :count].copy(),
                        data["tangents"][k, :count].copy(), float(data["mu"][k]), data["com"][k].copy()))
    print(f"{n} stances from {args.npz}", file=sys.stderr)

    # clamber with hpp-aligned pyramids.
    aligned, t_aligned, t_aligned_patches = [], [], []
    for corners, normals, _, mu, com in stances:
        tangents = [hpp_tangent(normals[j]) for j in range(0, len(corners), 4)]
        t0 = time.perf_counter()
        patches = [ContactPatch(corners[j:j + 4], normals[j], mu, tangent)
                   for j, tangent in zip(range(0, len(corners), 4), tangents)]
        t = time.perf_counter()
        aligned.append(is_static_equilibrium(patches, com, mass))
        t_aligned.append(time.perf_counter() - t)
        t_aligned_patches.append(time.perf_counter() - t0)
    aligned = np.array(aligned)
    # clamber with its own pyramids (stored results of bench_statics.py, recomputed here for timing).
    native, t_native = [], []
    for corners, normals, tangents, mu, com in stances:
        patches = [ContactPatch(corners[j:j + 4], normals[j], mu, tangents[j]) for j in range(0, len(corners), 4)]
        t = time.perf_counter()
        native.append(is_static_equilibrium(patches, com, mass))
        t_native.append(time.perf_counter() - t)
    native = np.array(native)
    assert np.array_equal(native, data["ours"][:n]), "clamber results differ from bench_statics.py's"

    results: dict[str, dict] = {}
    solvers = {"qpoases": hpp.SolverLP.SOLVER_LP_QPOASES, "clp": hpp.SolverLP.SOLVER_LP_CLP}
    algorithms = {"LP": hpp.EquilibriumAlgorithm.EQUILIBRIUM_ALGORITHM_LP,
                  "LP2": hpp.EquilibriumAlgorithm.EQUILIBRIUM_ALGORITHM_LP2,
                  "DLP": hpp.EquilibriumAlgorithm.EQUILIBRIUM_ALGORITHM_DLP}
    for solver_name, solver in solvers.items():
        for alg_name, alg in algorithms.items():
            name = f"{alg_name}/{solver_name}"
            print(f"hpp {name}", file=sys.stderr)
            eq = hpp.Equilibrium(f"bench_{alg_name}_{solver_name}", mass, 4, solver)
            verdicts, robustness, t_set, t_check, failures, unbounded = [], [], [], [], 0, 0
            with _QuietNative():
                run_lp_method(eq, alg, stances, com_height, verdicts, robustness, t_set, t_check)
            for value in robustness:
                if value == math.inf:
                    unbounded += 1
                elif math.isnan(value):
                    failures += 1
            verdicts_a = np.array(verdicts)
            robust_a = np.array(robustness)
            disagree = np.flatnonzero(verdicts_a != aligned)
            results[name] = {
                "set_new_contacts_median_us": median_us(t_set),
                "check_median_us": median_us(t_check),
                "check_plus_set_median_us": median_us(np.array(t_set) + np.array(t_check)),
                "unbounded_status": unbounded,
                "error_status": failures,
                "agreement_with_clamber_aligned_percent": round(100.0 * (1 - len(disagree) / n), 4),
                "disagreements_aligned": int(len(disagree)),
                "disagreements_aligned_abs_robustness_max_N":
                    float(np.max(np.abs(robust_a[disagree]))) if len(disagree) else None,
                "agreement_with_clamber_native_percent": round(100.0 * float((verdicts_a == native).mean()), 4),
                "agreement_with_exact_lp_native_percent":
                    round(100.0 * float((verdicts_a == data["exact"][:n]).mean()), 4),
            }

    # Polytope projection: cdd double description once per stance, then H·w ≤ 0 per CoM.
    m = min(n, args.pp_limit)
    print(f"hpp PP on {m} stances", file=sys.stderr)
    eq = hpp.Equilibrium("bench_PP", mass, 4, hpp.SolverLP.SOLVER_LP_QPOASES)
    verdicts, t_set, t_check, failures = [], [], [], 0
    with _QuietNative():
        for corners, normals, _, mu, com in stances[:m]:
            t = time.perf_counter()
            ok_set = eq.setNewContacts(np.ascontiguousarray(corners), np.ascontiguousarray(normals), mu,
                                       hpp.EquilibriumAlgorithm.EQUILIBRIUM_ALGORITHM_PP)
            t_set.append(time.perf_counter() - t)
            t = time.perf_counter()
            status, ok = eq.checkRobustEquilibrium(np.array([com[0], com[1], com_height]))
            t_check.append(time.perf_counter() - t)
            if not ok_set or status != hpp.LP_status.LP_STATUS_OPTIMAL:
                failures += 1
            verdicts.append(bool(ok))
    verdicts_a = np.array(verdicts)
    results["PP (cdd)"] = {
        "stances": m,
        "set_new_contacts_median_us": median_us(t_set),
        "check_median_us": median_us(t_check),
        "failures_cdd_unstable": failures,
        "agreement_with_clamber_aligned_percent": round(100.0 * float((verdicts_a == aligned[:m]).mean()), 4),
        "agreement_with_clamber_native_percent": round(100.0 * float((verdicts_a == native[:m]).mean()), 4),
    }

    summary = {
        "stances": n,
        "hpp_centroidal_dynamics": _version("hpp-centroidal-dynamics"),
        "clamber_nnls_aligned_check_median_us": median_us(t_aligned),
        "clamber_nnls_native_check_median_us": median_us(t_native),
        "clamber_aligned_check_mean_us": round(float(np.mean(t_aligned)) * 1e6, 2),
        "clamber_aligned_patches_plus_check_median_us": median_us(t_aligned_patches),
        "clamber_aligned_vs_native_agreement_percent": round(100.0 * float((aligned == native).mean()), 4),
        "hpp": results,
        "ratios_same_run": {name: round(r["check_plus_set_median_us"] / median_us(t_aligned), 2)
                            for name, r in results.items() if "check_plus_set_median_us" in r},
        "ratios_same_run_with_patches": {name: round(r["check_plus_set_median_us"] / median_us(t_aligned_patches), 2)
                                         for name, r in results.items() if "check_plus_set_median_us" in r},
    }
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
