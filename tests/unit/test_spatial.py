"""Tests of clamber.model.spatial.SurfaceIndex: vertical projection, ray casting, and locality of the grid."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from clamber.model.spatial import MAX_CELLS_PER_SURFACE, SurfaceIndex
from clamber.model.types import Surface


def rectangle(index, x0, y0, x1, y1, z=0.0, kind="ground", friction=0.5) -> Surface:
    """Horizontal rectangle facing up (CCW seen from above)."""
    return Surface.from_vertices(index, np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]),
                                 friction, kind)


def wall_facing_minus_x(index, x, y0, y1, z0=0.0, z1=2.0, kind="wall") -> Surface:
    """Vertical rectangle in the plane x = ``x`` whose free side is -x."""
    vertices = np.array([[x, y0, z0], [x, y0, z1], [x, y1, z1], [x, y1, z0]])
    s = Surface.from_vertices(index, vertices, 0.5, kind)
    assert np.allclose(s.normal, [-1, 0, 0])
    return s


def ramp(index, tilt, kind="ground") -> Surface:
    """1 m x 1 m square through the origin, rising along +x by ``tilt`` (rad)."""
    c, s = math.cos(tilt), math.sin(tilt)
    vertices = np.array([[0, 0, 0], [c, 0, s], [c, 1, s], [0, 1, 0]])
    return Surface.from_vertices(index, vertices, 0.5, kind)


# --- project_down --------------------------------------------------------------------------------------

def test_project_down_highest_first():
    surfaces = [rectangle(0, 0, 0, 2, 2, z=0.0), rectangle(1, 0.5, 0.5, 1.5, 1.5, z=0.3),
                rectangle(2, 0, 0, 2, 2, z=-0.4)]
    index = SurfaceIndex(surfaces)
    hits = index.project_down(1.0, 1.0)
    assert [h.surface.index for h in hits] == [1, 0, 2]
    assert [h.distance for h in hits] == pytest.approx([0.3, 0.0, -0.4])
    np.testing.assert_allclose(hits[0].point, [1.0, 1.0, 0.3])
    # outside the small step only the two large rectangles remain
    assert [h.surface.index for h in index.project_down(0.2, 0.2)] == [0, 2]
    assert index.project_down(5.0, 5.0) == []


def test_project_down_on_a_slope_gives_the_plane_height():
    index = SurfaceIndex([ramp(0, math.radians(20))])
    (hit,) = index.project_down(0.5, 0.5)
    assert hit.distance == pytest.approx(0.5 * math.tan(math.radians(20)))
    assert index.project_down(0.5, 0.5, max_tilt=math.radians(10)) == []


def test_project_down_respects_kinds():
    surfaces = [rectangle(0, 0, 0, 1, 1, z=0.0, kind="ground"), rectangle(1, 0, 0, 1, 1, z=0.5, kind="wall"),
                rectangle(2, 0, 0, 1, 1, z=0.2, kind="any")]
    index = SurfaceIndex(surfaces)
    assert [h.surface.index for h in index.project_down(0.5, 0.5)] == [2, 0]            # default ground, any
    assert [h.surface.index for h in index.project_down(0.5, 0.5, kinds=("ground",))] == [0]
    assert [h.surface.index for h in index.project_down(0.5, 0.5, kinds=("wall",))] == [1]


def test_project_down_ignores_vertical_and_downward_surfaces():
    wall = wall_facing_minus_x(0, 0.5, 0.0, 1.0, kind="any")
    ceiling = Surface.from_vertices(1, np.array([[0, 0, 2], [0, 1, 2], [1, 1, 2], [1, 0, 2]]), 0.5, "any")
    assert ceiling.normal[2] == pytest.approx(-1.0)
    floor = rectangle(2, 0, 0, 1, 1, z=0.0, kind="any")
    index = SurfaceIndex([wall, ceiling, floor])
    hits = index.project_down(0.5, 0.5)          # exactly on the wall's plane, under the ceiling
    assert [h.surface.index for h in hits] == [2]


def test_project_down_batch_agrees_with_project_down():
    surfaces = [rectangle(0, 0, 0, 2, 2, z=0.0), rectangle(1, 0.5, 0.5, 1.5, 1.5, z=0.3),
                rectangle(2, 3, 0, 4, 1, z=0.1)]
    index = SurfaceIndex(surfaces)
    xy = np.array([[1.0, 1.0], [0.2, 0.2], [3.5, 0.5], [9.0, 9.0]])
    found, heights = index.project_down_batch(xy, z_reference=0.0, window=1.0)
    assert found.tolist() == [1, 0, 2, -1]
    assert heights[:3] == pytest.approx([0.3, 0.0, 0.1])
    assert math.isnan(heights[3])
    found, _ = index.project_down_batch(xy[:1], z_reference=0.0, window=0.1)   # the step is out of the window
    assert found.tolist() == [0]


# --- raycast ---------------------------------------------------------------------------------------------

def test_raycast_hits_a_wall_from_its_free_side():
    index = SurfaceIndex([wall_facing_minus_x(0, 1.0, -1.0, 1.0)])
    hit = index.raycast([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], max_distance=2.0)
    assert hit is not None and hit.surface.index == 0
    assert hit.distance == pytest.approx(1.0)
    np.testing.assert_allclose(hit.point, [1.0, 0.0, 1.0])
    # from behind the wall, pointing at it: no hit
    assert index.raycast([2.0, 0.0, 1.0], [-1.0, 0.0, 0.0], max_distance=2.0) is None
    # pointing away from it
    assert index.raycast([0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], max_distance=2.0) is None


def test_raycast_direction_need_not_be_unit():
    index = SurfaceIndex([wall_facing_minus_x(0, 1.0, -1.0, 1.0)])
    hit = index.raycast([0.0, 0.0, 1.0], [5.0, 0.0, 0.0], max_distance=2.0)
    assert hit is not None and hit.distance == pytest.approx(1.0)


def test_raycast_returns_the_nearest():
    far, near = wall_facing_minus_x(0, 1.5, -1.0, 1.0), wall_facing_minus_x(1, 0.8, -1.0, 1.0)
    index = SurfaceIndex([far, near])
    hit = index.raycast([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], max_distance=3.0)
    assert hit is not None and hit.surface.index == 1 and hit.distance == pytest.approx(0.8)
    # list order does not matter
    index = SurfaceIndex([wall_facing_minus_x(0, 0.8, -1.0, 1.0), wall_facing_minus_x(1, 1.5, -1.0, 1.0)])
    assert index.raycast([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], max_distance=3.0).surface.index == 0


def test_raycast_respects_max_distance():
    index = SurfaceIndex([wall_facing_minus_x(0, 1.0, -1.0, 1.0)])
    assert index.raycast([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], max_distance=0.9) is None
    assert index.raycast([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], max_distance=1.1) is not None


def test_raycast_misses_beside_the_polygon_and_respects_kinds():
    index = SurfaceIndex([wall_facing_minus_x(0, 1.0, -1.0, 1.0)])
    assert index.raycast([0.0, 1.5, 1.0], [1.0, 0.0, 0.0], max_distance=2.0) is None     # beside it
    assert index.raycast([0.0, 0.0, 2.5], [1.0, 0.0, 0.0], max_distance=2.0) is None     # above it
    assert index.raycast([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], max_distance=2.0, kinds=("ground",)) is None


def test_raycast_behind_origin_is_ignored():
    index = SurfaceIndex([wall_facing_minus_x(0, 1.0, -1.0, 1.0)])
    # the ray faces the wall's free side but the wall lies behind its origin (t < 0)
    assert index.raycast([1.5, 0.0, 1.0], [1.0, 0.0, 0.0], max_distance=5.0) is None


# --- locality --------------------------------------------------------------------------------------------

def grid(n=20, size=0.2, pitch=0.5) -> list[Surface]:
    return [rectangle(i * n + j, i * pitch, j * pitch, i * pitch + size, j * pitch + size)
            for i in range(n) for j in range(n)]


def test_near_returns_only_a_handful_of_400_surfaces():
    index = SurfaceIndex(grid())
    near = index.near(np.array([5.05, 5.05]), np.array([5.15, 5.15]))
    assert 1 <= len(near) <= 4
    assert any(s.index == 10 * 20 + 10 for s in near)
    assert len(index.near(np.array([-3.0, -3.0]), np.array([-2.0, -2.0]))) == 0


def test_project_down_looks_only_at_nearby_surfaces(monkeypatch):
    surfaces = grid()
    index = SurfaceIndex(surfaces)
    looked: list[int] = []
    original = Surface.inside_margin

    def counting(self, points):
        looked.append(self.index)
        return original(self, points)

    monkeypatch.setattr(Surface, "inside_margin", counting)
    hits = index.project_down(5.1, 5.1)
    assert [h.surface.index for h in hits] == [210]
    assert len(looked) <= 4
    looked.clear()
    assert index.raycast([5.1, 5.1, 1.0], [0.0, 0.0, -1.0], max_distance=2.0, kinds=("ground",)).surface.index == 210
    assert len(looked) <= 4


def test_near_with_a_huge_box_returns_everything_quickly():
    index = SurfaceIndex(grid(n=5))
    assert len(index.near(np.array([-1e6, -1e6]), np.array([1e6, 1e6]))) == 25


def test_a_huge_surface_is_indexed_without_enumerating_its_cells():
    # 20 km x 20 km is 1.6e9 grid cells of 0.5 m: it must not be rasterised
    floor = rectangle(0, -1e4, -1e4, 1e4, 1e4, z=0.0)
    step = rectangle(1, 0, 0, 1, 1, z=0.2)
    index = SurfaceIndex([floor, step])
    assert [h.surface.index for h in index.project_down(0.5, 0.5)] == [1, 0]
    assert [h.surface.index for h in index.project_down(9000.0, -9000.0)] == [0]
    assert {s.index for s in index.near(np.array([0.1, 0.1]), np.array([0.2, 0.2]))} == {0, 1}
    found, heights = index.project_down_batch(np.array([[0.5, 0.5], [50.0, 50.0]]), 0.0, 1.0)
    assert found.tolist() == [1, 0] and heights == pytest.approx([0.2, 0.0])
    assert MAX_CELLS_PER_SURFACE < 1.6e9


def test_an_almost_vertical_surface_with_an_end_on_edge_builds_cleanly():
    # a wall whose first vertex is 4 mm off its plane (within the loader's planarity tolerance):
    # the normal is no longer exactly horizontal, and the edge (3, 0.6, 0)-(3, 0.6, 2) projects to a point
    vertices = np.array([[0, 0.604, 0], [3, 0.6, 0], [3, 0.6, 2], [0, 0.6, 2]])
    wall = Surface.from_vertices(0, vertices, 0.5, "any")
    assert 0 < abs(wall.normal[2]) < 1e-2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        index = SurfaceIndex([wall, rectangle(1, 0, 0, 3, 0.5)])
        found, _ = index.project_down_batch(np.array([[1.0, 0.2]]), 0.0, 1.0)
    assert found.tolist() == [1]
