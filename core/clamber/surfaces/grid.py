"""A height map's neighbour graph as array operations on its grid (``clamber surfaces``, issue 14).

A cloud's neighbours come from a k-d tree and every test gathers both ends
of each pair from the point arrays; a height map's neighbours are the cells
left, right, above and below, so the same tests are slices of the
``rows × cols`` arrays (no gather of two million pairs): the normal of a
cell is the height gradient's, two 4-neighbours agree when their normals
are within ``angle`` and the second lies within ``offset`` of the first's
tangent plane — the criterion of :func:`clamber.surfaces.planes.agreeing`,
evaluated with the same arithmetic, so the regions grown are the same.

The pairs are listed as the generic graph lists them — the horizontal pairs
row by row, then the vertical ones — since the boundary settling
(:func:`clamber.surfaces.split.settle`) breaks exact ties in pair order.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage


def grid_points(heights: np.ndarray, resolution: float, origin: np.ndarray) -> np.ndarray:
    """Cell centres (rows·cols × 3, row-major) of ``heights[row, col]``: col along +x, row along +y."""
    rows, cols = heights.shape
    points = np.empty((rows, cols, 3))
    points[:, :, 0] = (np.arange(cols, dtype=float) * resolution)[None, :] + origin[0]
    points[:, :, 1] = (np.arange(rows, dtype=float) * resolution)[:, None] + origin[1]
    points[:, :, 2] = heights + origin[2]
    return points.reshape(-1, 3)


def grid_normals(points: np.ndarray, grid: tuple[int, int]) -> np.ndarray:
    """Unit cell normals (rows·cols × 3) from the central differences of the heights."""
    rows, cols = grid
    z = points[:, 2].reshape(rows, cols)
    step_x, step_y = points[1, 0] - points[0, 0], points[cols, 1] - points[0, 1]
    dz_dy, dz_dx = np.gradient(z, step_y, step_x)
    normals = np.empty((rows, cols, 3))
    np.negative(dz_dx, out=normals[:, :, 0])
    np.negative(dz_dy, out=normals[:, :, 1])
    normals[:, :, 2] = 1.0
    length = np.multiply(dz_dx, dz_dx, out=dz_dx)   # |(-dz/dx, -dz/dy, 1)|, summed in the order
    length += np.multiply(dz_dy, dz_dy, out=dz_dy)  # np.linalg.norm sums it (in place: the map's
    length += 1.0                                   # arrays are large, fresh memory is slow to touch)
    normals /= np.sqrt(length, out=length)[:, :, None]
    return normals.reshape(-1, 3)


@dataclass(frozen=True)
class GridGraph:
    """A height map's agreeing 4-neighbour pairs as two masks: ``horizontal[r, c]`` joins cell ``(r, c)``
    to ``(r, c + 1)``, ``vertical[r, c]`` joins it to ``(r + 1, c)``."""

    shape: tuple[int, int]
    horizontal: np.ndarray
    vertical: np.ndarray

    def labels(self) -> np.ndarray:
        """The connected-component label of each cell (row-major), numbered in order of each
        component's first cell — as :func:`clamber.surfaces.planes.components` numbers them.

        The cells are the even pixels of a ``(2 rows - 1) × (2 cols - 1)`` image whose odd pixels
        between two cells are set where the pair agrees; 4-connected labelling of it
        (``scipy.ndimage.label``) joins exactly the cells the pairs join.
        """
        rows, cols = self.shape
        image = np.zeros((2 * rows - 1, 2 * cols - 1), dtype=bool)
        image[::2, ::2] = True
        image[::2, 1::2] = self.horizontal
        image[1::2, ::2] = self.vertical
        labelled, _ = ndimage.label(image)
        return (labelled[::2, ::2] - 1).ravel().astype(np.int64)

    def pairs(self, members: np.ndarray) -> np.ndarray:
        """The agreeing pairs ``(i, j)`` with both cells in ``members`` (horizontal, then vertical)."""
        inside = np.zeros(self.shape, dtype=bool)
        inside.flat[members] = True
        return neighbour_pairs(self.shape, self.horizontal & inside[:, :-1] & inside[:, 1:],
                               self.vertical & inside[:-1, :] & inside[1:, :])

    def crossing(self, owner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All 4-neighbour pairs ``(i, j)`` (agreeing or not) whose cells are owned by two different parts
        (``owner`` ≥ 0), in the order of :func:`neighbour_pairs`."""
        rows, cols = self.shape
        at = owner.reshape(rows, cols)
        horizontal = (at[:, :-1] >= 0) & (at[:, 1:] >= 0) & (at[:, :-1] != at[:, 1:])
        vertical = (at[:-1, :] >= 0) & (at[1:, :] >= 0) & (at[:-1, :] != at[1:, :])
        pairs = neighbour_pairs(self.shape, horizontal, vertical)
        return pairs[:, 0], pairs[:, 1]


def neighbour_pairs(grid: tuple[int, int], horizontal: np.ndarray, vertical: np.ndarray) -> np.ndarray:
    """The 4-neighbour pairs ``(i, j)`` where the masks (``rows × cols-1``, ``rows-1 × cols``) hold:
    the horizontal ones row by row, then the vertical ones."""
    rows, cols = grid
    left = np.flatnonzero(horizontal)
    left += left // (cols - 1)           # mask index r (cols - 1) + c -> cell index r cols + c
    below = np.flatnonzero(vertical)     # mask index r cols + c is the cell index
    pairs = np.empty((len(left) + len(below), 2), dtype=np.int64)
    pairs[:len(left), 0], pairs[:len(left), 1] = left, left + 1
    pairs[len(left):, 0], pairs[len(left):, 1] = below, below + cols
    return pairs


def grid_graph(points: np.ndarray, grid: tuple[int, int], angle: float,
               offset: float) -> tuple[np.ndarray, GridGraph]:
    """Cell normals and the 4-neighbour pairs that agree (region growing's edges).

    Parameters
    ----------
    points
        Cell centres, row-major (:func:`grid_points`).
    grid
        ``(rows, cols)``.
    angle, offset
        Largest angle (rad) between neighbour normals and largest distance (m)
        of a neighbour from a cell's tangent plane for the two to join.
    """
    rows, cols = grid
    normals = grid_normals(points, grid)
    cells, at = points.reshape(rows, cols, 3), normals.reshape(rows, cols, 3)
    cos_angle = math.cos(angle)
    masks = []
    for first, second, first_normal, second_normal in (
            (cells[:, :-1], cells[:, 1:], at[:, :-1], at[:, 1:]),
            (cells[:-1, :], cells[1:, :], at[:-1, :], at[1:, :])):
        facing = np.einsum("...k,...k->...", first_normal, second_normal)
        distance = np.abs(np.einsum("...k,...k->...", second - first, first_normal))
        masks.append((facing >= cos_angle) & (distance <= offset))
    return normals, GridGraph((rows, cols), *masks)


__all__ = ["GridGraph", "grid_graph", "grid_points"]
