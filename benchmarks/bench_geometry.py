"""shapely 2 against clamber's NumPy geometry, and scipy's public NNLS against its private kernel, on hot-path shapes.

The shapes are those of one expansion of the quasi-static planner (Ch. III):

* **distance** — the balance test's query (:meth:`QuasiStatic._within_reach_of_polygon`): the torso
  points of all candidates that share a support (2 per candidate, 20–200 points) against that support's
  static-equilibrium polygon (4–16 vertices; built once per support, so its construction is counted);
* **footprint** — the footprint test: the 4 corners of each candidate footprint inside its surface polygon
  (4 vertices), all candidates of an expansion on one surface (10–100 candidates);
* **single point** — one point against one polygon (:func:`clamber.model.geometry.polygon_distance`,
  the kinematics plugin's CoM test: once per IK solution, not per candidate);
* **NNLS** — the residual of ``G λ = w, λ ≥ 0`` for a 2-foot support (6 × 32) and the vertical-in-cone test
  (3 × 8), as :mod:`clamber.physics.statics` runs it.

``python benchmarks/bench_geometry.py`` prints the median of 200 repetitions of each, in µs.
"""
from __future__ import annotations

import statistics
import time

import numpy as np
import shapely
from scipy.optimize import nnls
from scipy.spatial import ConvexHull

from clamber.model.geometry import distances_to_convex_polygon, polygon_distance
from clamber.physics.statics import contact_patch, wrench_generators


def numpy_distances(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """The NumPy broadcast over points × edges that shapely replaced in clamber.model.geometry."""
    edge = (np.roll(vertices, -1, axis=0) - vertices)[None, :, :]
    rel = points[:, None, :] - vertices[None, :, :]
    t = np.clip(np.sum(rel * edge, axis=2) / np.maximum(np.sum(edge * edge, axis=2), 1e-18), 0.0, 1.0)
    nearest = np.linalg.norm(rel - t[..., None] * edge, axis=2).min(axis=1)
    cross = edge[..., 0] * rel[..., 1] - edge[..., 1] * rel[..., 0]
    return np.where(np.all(cross >= 0.0, axis=1), 0.0, nearest)


def python_distance(vertices: np.ndarray, point: np.ndarray) -> float:
    """The plain-Python single-point loop that clamber.physics.statics.polygon_distance was."""
    vertices_list = vertices.tolist()
    px, py = float(point[0]), float(point[1])
    x0, y0 = vertices_list[-1]
    for x1, y1 in vertices_list:
        if (x1 - x0) * (py - y0) - (y1 - y0) * (px - x0) < 0.0:
            break
        x0, y0 = x1, y1
    else:
        return 0.0
    best = float("inf")
    x0, y0 = vertices_list[-1]
    for x1, y1 in vertices_list:
        ex, ey, rx, ry = x1 - x0, y1 - y0, px - x0, py - y0
        t = min(max((rx * ex + ry * ey) / max(ex * ex + ey * ey, 1e-18), 0.0), 1.0)
        best = min(best, (rx - t * ex) ** 2 + (ry - t * ey) ** 2)
        x0, y0 = x1, y1
    return best ** 0.5


def median_us(function, repeat: int = 200) -> float:
    function()
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return 1e6 * statistics.median(times)


def convex(rng: np.random.Generator, k: int) -> np.ndarray:
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, k))
    points = np.column_stack([0.3 * np.cos(angles), 0.2 * np.sin(angles)])
    return points[ConvexHull(points).vertices]


def main() -> None:
    rng = np.random.default_rng(0)
    print("distance: points vs polygon (µs)     numpy   shapely(+polygon, clamber's)  shapely(prebuilt)")
    for k in (4, 8, 16):
        polygon = convex(rng, k)
        for n in (20, 200):
            points = rng.normal(0.0, 0.4, (n, 2))
            ours = median_us(lambda: numpy_distances(points, polygon))
            built = shapely.Polygon(polygon)
            theirs = median_us(lambda: distances_to_convex_polygon(points, polygon))
            prebuilt = median_us(lambda: shapely.distance(built, shapely.points(points)))
            np.testing.assert_allclose(numpy_distances(points, polygon), distances_to_convex_polygon(points, polygon),
                                       atol=1e-12)
            print(f"  {k:2d} vertices {n:4d} points      {ours:7.1f}   {theirs:7.1f}                      {prebuilt:7.1f}")

    print("footprint: corners in a quad (µs)   numpy margins  shapely.contains_xy(+polygon)")
    quad = np.array([[0.0, 0.0], [1.5, 0.0], [1.5, 1.0], [0.0, 1.0]])
    edges = np.roll(quad, -1, axis=0) - quad
    normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]
    offsets = np.einsum("ij,ij->i", normals, quad)
    for n in (10, 100):
        corners = rng.uniform(-0.1, 1.6, (n, 4, 2))
        ours = median_us(lambda: -np.max(corners @ normals.T - offsets, axis=-1).min(axis=1) >= 0.0)
        flat = corners.reshape(-1, 2)

        def with_shapely():
            polygon = shapely.Polygon(quad)
            shapely.prepare(polygon)
            return shapely.contains_xy(polygon, flat[:, 0], flat[:, 1]).reshape(n, 4).all(axis=1)

        theirs = median_us(with_shapely)
        print(f"  {n:4d} footprints                {ours:7.1f}        {theirs:7.1f}")

    polygon = convex(rng, 8)
    point = np.array([0.5, 0.1])
    loop = median_us(lambda: python_distance(polygon, point), 2000)
    ours = median_us(lambda: numpy_distances(point[None, :], polygon), 2000)
    theirs = median_us(lambda: polygon_distance(polygon, point), 2000)
    assert abs(python_distance(polygon, point) - polygon_distance(polygon, point)) < 1e-12
    print(f"single point, 8 vertices (µs): plain Python {loop:.1f}, numpy {ours:.1f}, "
          f"shapely (+polygon, clamber's) {theirs:.1f}")

    feet = [contact_patch(np.array([0.0, y, 0.0]), np.eye(3), (0.2, 0.12), 0.5) for y in (0.1, -0.1)]
    generators = np.ascontiguousarray(wrench_generators(feet))
    wrench = np.array([0.0, 0.0, 1.0, 0.03, -0.02, 0.0])
    directions = np.ascontiguousarray(np.hstack([p.edge_directions() for p in feet]))
    up = np.array([0.0, 0.0, 1.0])
    from scipy.optimize._slsqplib import nnls as kernel  # scipy's private compiled kernel (scipy 1.15+)

    for name, a, b in (("6x32 wrench", generators, wrench), ("3x8 vertical", directions, up)):
        private = median_us(lambda: kernel(a, b, 3 * a.shape[1]), 2000)
        public = median_us(lambda: nnls(a, b), 2000)
        assert abs(kernel(a, b, 3 * a.shape[1])[1] - nnls(a, b)[1]) < 1e-12
        print(f"NNLS {name} (µs): private kernel {private:.1f}, scipy.optimize.nnls {public:.1f}")


def replay(scenes: tuple[str, ...] = ("flat", "rubble_field", "walk_flat_with_wall", "random_surfaces"),
           expansions: int = 150, rounds: int = 7) -> None:
    """The decisive measurement: every distance query the balance test makes while planning ``scenes``
    (``expansions`` each), recorded, then replayed through both implementations (interleaved rounds)."""
    import clamber.builtin.quasistatic.checker as checker
    from clamber.app.cli import compose, run_plan

    calls: list[tuple[np.ndarray, np.ndarray]] = []
    recorded = checker.distances_to_convex_polygon

    def record(points, polygon):
        calls.append((np.array(points), np.array(polygon)))
        return recorded(points, polygon)

    checker.distances_to_convex_polygon = record
    try:
        for scene in scenes:
            cfg, registry = compose([f"env={scene}", "out=/dev/null", "plot=null", "progress=false",
                                     f"max_expansions={expansions}", "time_limit=60"])
            run_plan(cfg, registry, quiet=True)
    finally:
        checker.distances_to_convex_polygon = recorded
    sizes = [len(p) for p, _ in calls]
    per_call: dict[str, list[float]] = {"numpy": [], "shapely": []}
    for _ in range(rounds):
        for name, function in (("numpy", numpy_distances), ("shapely", distances_to_convex_polygon)):
            started = time.perf_counter()
            for points, polygon in calls:
                function(points, polygon)
            per_call[name].append(1e6 * (time.perf_counter() - started) / len(calls))
    print(f"replay of {len(calls)} balance-test queries ({', '.join(scenes)}; points per query: median "
          f"{statistics.median(sizes):.0f}, max {max(sizes)}): " + ", ".join(
              f"{name} {statistics.median(times):.1f} µs" for name, times in per_call.items()))


if __name__ == "__main__":
    main()
    replay()
