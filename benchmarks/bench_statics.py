#!/usr/bin/env python
"""Benchmark of clamber.physics.statics on random multi-contact stances (a script, not a test).

Generates random stances — two feet on patches tilted up to ±25° near the
ground at random positions and yaws within reach, 0–2 palms on walls or
tilted surfaces near shoulder height, one friction coefficient μ ∈ [0.3, 1]
per stance — each with a random CoM XY near the feet, and measures

(a) :func:`clamber.physics.statics.is_static_equilibrium` (NNLS on the CWC generators):
    time per check and checks per second;
(b) :func:`clamber.physics.statics.static_equilibrium_polygon`: time per stance, then
    the point-in-polygon test (:func:`clamber.physics.statics.polygon_distance` == 0);
(c) agreement of both with an exact LP (scipy ``linprog``, HiGHS) on force
    generators built independently from the contact poses;
(d) that LP's own time per check, the baseline.

Prints one JSON object on stdout (progress on stderr). ``--npz PATH`` saves the
stances for ``bench_statics_hpp.py``. Polygons are computed on the first
1000 stances by default (``--polygon-stances 0``: all) to keep the run near a
minute. Usage::

    .venv/bin/python benchmarks/bench_statics.py [--stances 10000] [--npz /tmp/stances.npz]
"""
from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time

import numpy as np
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

from clamber.model.geometry import frame_from_normal_and_heading, frame_from_normal_up
from clamber.physics.statics import contact_patch, is_static_equilibrium, polygon_distance, static_equilibrium_polygon

FOOT = (0.22, 0.12)
PALM = (0.10, 0.08)
MASS = 60.0
GRAVITY = 9.81


def tilted_normal(tilt: float, azimuth: float) -> np.ndarray:
    return np.array([math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)])


def random_stance(rng: np.random.Generator):
    """``(contacts, mu, com_xy)`` with contacts a list of ``(position, rotation, size)``."""
    heading = rng.uniform(-math.pi, math.pi)
    base = np.append(rng.uniform(-3.0, 3.0, 2), rng.uniform(-0.5, 0.5))
    rot = Rotation.from_euler("z", heading).as_matrix()
    mu = rng.uniform(0.3, 1.0)
    contacts = []
    for side in (1.0, -1.0):
        local = np.array([rng.uniform(-0.2, 0.2), side * rng.uniform(0.06, 0.25), rng.uniform(-0.1, 0.1)])
        normal = tilted_normal(math.radians(rng.uniform(0.0, 25.0)), rng.uniform(-math.pi, math.pi))
        rotation = frame_from_normal_and_heading(normal, heading + rng.uniform(-0.5, 0.5))
        contacts.append((base + rot @ local, rotation, FOOT))
    for side in rng.permutation([1.0, -1.0])[: rng.integers(0, 3)]:
        local = np.array([rng.uniform(-0.1, 0.6), side * rng.uniform(0.2, 0.6), rng.uniform(1.0, 1.5)])
        if rng.random() < 0.6:                      # a wall (±0.3 rad off vertical) facing the robot
            azimuth = math.atan2(-local[1], -local[0]) + heading + rng.uniform(-0.5, 0.5)
            elevation = rng.uniform(-0.3, 0.3)
            normal = np.array([math.cos(elevation) * math.cos(azimuth),
                               math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])
        else:                                       # a tilted surface (table, rail top), up to 60°
            normal = tilted_normal(math.radians(rng.uniform(0.0, 60.0)), rng.uniform(-math.pi, math.pi))
        contacts.append((base + rot @ local, frame_from_normal_up(normal), PALM))
    feet = 0.5 * (contacts[0][0][:2] + contacts[1][0][:2])
    com = feet + rng.normal(0.0, 0.15, 2)
    return contacts, mu, com


def lp_matrix(contacts, mu: float) -> np.ndarray:
    """Force generators ``[f; p × f]`` (about the world origin) built straight from the poses."""
    blocks = []
    for position, rotation, (lx, ly) in contacts:
        edges = np.array([(mu, 0, 1), (0, mu, 1), (-mu, 0, 1), (0, -mu, 1)], dtype=float) @ rotation.T
        local = np.array([(lx / 2, ly / 2, 0), (-lx / 2, ly / 2, 0), (-lx / 2, -ly / 2, 0), (lx / 2, -ly / 2, 0)])
        corners = position + local @ rotation.T
        forces = np.tile(edges, (4, 1))                      # corner-major, 16 × 3
        torques = np.cross(np.repeat(corners, 4, axis=0), forces)
        blocks.append(np.hstack([forces, torques]))
    return np.vstack(blocks).T


def lp_feasible(a_eq: np.ndarray, com: np.ndarray) -> bool:
    weight = MASS * GRAVITY
    b_eq = np.array([0.0, 0.0, weight, weight * com[1], -weight * com[0], 0.0])
    result = linprog(np.zeros(a_eq.shape[1]), A_eq=a_eq, b_eq=b_eq, bounds=(0, None), method="highs")
    if result.status not in (0, 2):
        raise RuntimeError(result.message)
    return result.status == 0


def stats(times_s: list[float]) -> dict:
    t = np.asarray(times_s) * 1e6
    return {"median_us": round(float(np.median(t)), 2), "mean_us": round(float(t.mean()), 2),
            "p90_us": round(float(np.percentile(t, 90)), 2), "max_us": round(float(t.max()), 2)}


def signed_distance(polygon: np.ndarray, point: np.ndarray) -> float:
    """Distance outside (> 0) or minus the depth inside (< 0) of a CCW polygon."""
    from clamber.model.geometry import polygon_halfplanes

    if len(polygon) < 3:
        return polygon_distance(polygon, point)
    a, b = polygon_halfplanes(polygon)
    depth = float(np.max(a @ point - b))
    return polygon_distance(polygon, point) if depth > 0 else depth


def progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--stances", type=int, default=10_000)
    parser.add_argument("--polygon-stances", type=int, default=1000,
                        help="stances (the first N) whose polygon is computed (~10-40 ms each); 0: all")
    parser.add_argument("--tolerance", type=float, default=1e-5, help="polygon tolerance (m)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--npz", default=None, help="save the stances here for bench_statics_hpp.py")
    args = parser.parse_args()
    n = args.stances
    n_poly = n if args.polygon_stances <= 0 else min(n, args.polygon_stances)

    rng = np.random.default_rng(args.seed)
    progress(f"generating {n} stances")
    stances = [random_stance(rng) for _ in range(n)]
    t0 = time.perf_counter()
    patch_sets = [[contact_patch(p, r, s, mu) for p, r, s in contacts] for contacts, mu, _ in stances]
    patch_time = (time.perf_counter() - t0) / n
    n_contacts = np.array([len(c) for c, _, _ in stances])

    # Warm-up (imports, first solver set-up).
    for patches, (_, _, com) in zip(patch_sets[:20], stances[:20]):
        is_static_equilibrium(patches, com, MASS)
        static_equilibrium_polygon(patches, MASS, tolerance=args.tolerance)

    progress("(a) is_static_equilibrium")
    ours, t_ours = [], []
    clock = time.perf_counter
    for patches, (_, _, com) in zip(patch_sets, stances):
        t = clock()
        result = is_static_equilibrium(patches, com, MASS)
        t_ours.append(clock() - t)
        ours.append(result)
    total_ours = sum(t_ours)

    progress("(d) exact LP (HiGHS)")
    matrices = [lp_matrix(contacts, mu) for contacts, mu, _ in stances]
    exact, t_lp = [], []
    for k, (a_eq, (_, _, com)) in enumerate(zip(matrices, stances)):
        t = clock()
        exact.append(lp_feasible(a_eq, com))
        t_lp.append(clock() - t)
        if k % 2000 == 1999:
            progress(f"  {k + 1}/{n}")

    progress(f"(b) static_equilibrium_polygon on {n_poly} stances")
    polygons, t_poly, t_pip, inside = [], [], [], []
    for k in range(n_poly):
        patches, com = patch_sets[k], stances[k][2]
        t = clock()
        polygon = static_equilibrium_polygon(patches, MASS, tolerance=args.tolerance)
        t_poly.append(clock() - t)
        t = clock()
        result = polygon_distance(polygon, com) == 0.0
        t_pip.append(clock() - t)
        polygons.append(polygon)
        inside.append(result)
        if k % 2000 == 1999:
            progress(f"  {k + 1}/{n_poly}")

    ours_a, exact_a, inside_a = np.array(ours), np.array(exact), np.array(inside)
    check_disagree = np.flatnonzero(ours_a != exact_a)
    poly_disagree = np.flatnonzero(inside_a != exact_a[:n_poly])
    poly_disagree_dist = [abs(signed_distance(polygons[k], stances[k][2])) if len(polygons[k]) >= 3 else None
                          for k in poly_disagree]
    empty = sum(len(p) == 0 for p in polygons)
    # Regions clipped by the ±10 m search box: unbounded (e.g. palms squeezing opposite walls;
    # the model has no force limits).
    reaching_box = sum(len(p) > 0 and float(np.ptp(p, axis=0).max()) > 5.0 for p in polygons)
    by_count = {}
    for c in sorted(set(n_contacts.tolist())):
        idx = np.flatnonzero(n_contacts[:n_poly] == c)
        by_count[str(c)] = {"stances": int(len(idx)),
                            "polygon_median_ms": round(float(np.median(np.array(t_poly)[idx])) * 1e3, 3)
                            if len(idx) else None,
                            "check_median_us": round(float(np.median(np.array(t_ours)[n_contacts == c])) * 1e6, 2)}
    lp_mean = float(np.mean(t_lp))
    summary = {
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine()},
        "stances": n,
        "contacts_per_stance": {str(c): int((n_contacts == c).sum()) for c in sorted(set(n_contacts.tolist()))},
        "feasible_fraction_exact_lp": round(float(exact_a.mean()), 4),
        "patch_construction_us_per_stance": round(patch_time * 1e6, 2),
        "a_is_static_equilibrium": {**stats(t_ours), "checks_per_s": round(n / total_ours)},
        "b_polygon": {
            "stances": n_poly,
            "tolerance_m": args.tolerance,
            "per_stance_ms": {k.replace("_us", "_ms"): round(v / 1e3, 3) for k, v in stats(t_poly).items()},
            "empty": int(empty),
            "unbounded_reaching_box": int(reaching_box),
            "vertices_median": float(np.median([len(p) for p in polygons])) if polygons else None,
            "point_in_polygon": stats(t_pip),
            "by_contact_count": by_count,
        },
        "c_agreement_with_exact_lp": {
            "is_static_equilibrium_percent": round(100.0 * (1 - len(check_disagree) / n), 4),
            "is_static_equilibrium_disagreements": int(len(check_disagree)),
            "polygon_percent": round(100.0 * (1 - len(poly_disagree) / max(n_poly, 1)), 4),
            "polygon_disagreements": int(len(poly_disagree)),
            "polygon_disagreement_max_boundary_distance_m":
                max((d for d in poly_disagree_dist if d is not None), default=None),
        },
        "d_exact_lp_baseline": {**stats(t_lp), "checks_per_s": round(1.0 / lp_mean)},
        "ratios_same_run": {
            "lp_over_nnls_check_median": round(float(np.median(t_lp) / np.median(t_ours)), 1),
            "polygon_over_lp_check_median": round(float(np.median(t_poly) / np.median(t_lp)), 2) if t_poly else None,
            "lp_over_point_in_polygon_median": round(float(np.median(t_lp) / np.median(t_pip)), 1) if t_pip else None,
            "polygon_breakeven_checks_per_stance":
                round(float(np.median(t_poly) / (np.median(t_ours) - np.median(t_pip))), 1)
                if t_poly and np.median(t_ours) > np.median(t_pip) else None,
        },
    }
    print(json.dumps(summary, indent=2))

    if args.npz:
        max_corners = 4 * int(n_contacts.max())
        corners = np.zeros((n, max_corners, 3))
        normals = np.zeros((n, max_corners, 3))
        tangents = np.zeros((n, max_corners, 3))
        for k, patches in enumerate(patch_sets):
            for j, patch in enumerate(patches):
                corners[k, 4 * j:4 * j + 4] = patch.corners
                normals[k, 4 * j:4 * j + 4] = patch.normal
                tangents[k, 4 * j:4 * j + 4] = patch.tangent
        np.savez_compressed(args.npz, corners=corners, normals=normals, tangents=tangents,
                            contacts=n_contacts, mu=np.array([mu for _, mu, _ in stances]),
                            com=np.array([com for _, _, com in stances]), mass=MASS,
                            ours=ours_a, exact=exact_a)
        progress(f"stances saved to {args.npz}")


if __name__ == "__main__":
    main()
