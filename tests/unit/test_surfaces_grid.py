"""A height map's region growing on its grid (clamber.surfaces.grid) agrees with the generic neighbour graph."""
from __future__ import annotations

import math

import numpy as np

from clamber.surfaces.grid import grid_graph, grid_points, neighbour_pairs
from clamber.surfaces.planes import agreeing, components
from clamber.surfaces.split import crossing_pairs


def terraced_map(seed: int) -> np.ndarray:
    """A 60 x 80 map: 10-cell blocks 0-30 cm high, a tilted ramp, 3 mm noise on part of it."""
    rng = np.random.default_rng(seed)
    heights = np.kron(rng.integers(0, 4, size=(6, 8)) * 0.1, np.ones((10, 10)))
    heights[:, 40:60] += np.linspace(0.0, 0.2, 20)[None, :]
    heights[30:, :] += rng.normal(0.0, 0.003, size=(30, 80))
    return heights


def generic_graph(points: np.ndarray, normals: np.ndarray, shape: tuple[int, int], angle: float, offset: float):
    """All 4-neighbour pairs and the agreeing ones, tested pair by pair as a cloud's k-NN pairs are."""
    rows, cols = shape
    index = np.arange(rows * cols).reshape(rows, cols)
    pairs = np.concatenate([np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()]),
                            np.column_stack([index[:-1, :].ravel(), index[1:, :].ravel()])])
    gap = points[pairs[:, 1]] - points[pairs[:, 0]]
    distance = np.abs(np.einsum("ij,ij->i", gap, normals[pairs[:, 0]]))
    return pairs, agreeing(pairs, normals, distance, np.zeros(len(pairs)), angle, offset)


def test_grid_region_growing_gives_the_labels_pairs_and_crossings_of_the_generic_graph():
    angle, offset = math.radians(10.0), 0.02
    for seed in (0, 1, 2):
        heights = terraced_map(seed)
        points = grid_points(heights, 0.01, np.array([0.5, -1.0, 0.2]))
        assert np.array_equal(points[81], [0.51, -0.99, heights[1, 1] + 0.2])   # row along +y, col along +x
        normals, graph = grid_graph(points, heights.shape, angle, offset)
        pairs, grown = generic_graph(points, normals, heights.shape, angle, offset)
        assert 0 < len(grown) < len(pairs)   # the block edges and the noise break some pairs
        assert np.array_equal(neighbour_pairs(heights.shape, graph.horizontal, graph.vertical), grown)
        labels = components(len(points), grown)
        assert np.array_equal(graph.labels(), labels)
        region = np.flatnonzero(labels == labels[0])
        assert np.array_equal(graph.pairs(region), grown[np.isin(grown[:, 0], region)])
        owner = np.where(labels % 3 == 0, -1, labels)   # some cells owned by no part
        i, j = graph.crossing(owner)
        expected_i, expected_j = crossing_pairs(pairs, owner)
        assert len(i) > 0 and np.array_equal(i, expected_i) and np.array_equal(j, expected_j)
