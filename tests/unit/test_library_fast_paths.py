"""The library's fast paths give what the plain ones give: ``.npy`` blobs, stacked quaternions."""
from __future__ import annotations

import io

import numpy as np
import pytest

from clamber_library.distance import SequenceStack, hausdorff_to_many
from clamber_library.sequence import ContactSequence
from clamber_library.store import _array, _blob


@pytest.mark.parametrize("array", [np.arange(12.0).reshape(4, 3), np.eye(3)[None].repeat(5, axis=0),
                                   np.arange(7), np.zeros((0, 3)), np.asfortranarray(np.arange(12.0).reshape(3, 4)),
                                   np.array(2.5), np.array([True, False])])
def test_npy_blobs_read_as_numpy_loads_them(array: np.ndarray) -> None:
    blob = _blob(array)
    got, expected = _array(blob), np.load(io.BytesIO(blob), allow_pickle=False)
    assert got.dtype == expected.dtype and got.shape == expected.shape and np.array_equal(got, expected)
    assert got.flags.writeable
    with pytest.raises(ValueError):
        _array(blob[:-1] if array.size else blob[:8])   # truncated: numpy's own error


def _sequence(rng: np.random.Generator, n: int) -> ContactSequence:
    angles = rng.uniform(-np.pi, np.pi, n)
    c, s = np.cos(angles), np.sin(angles)
    rotations = np.zeros((n, 3, 3))
    rotations[:, 0, 0], rotations[:, 0, 1], rotations[:, 1, 0], rotations[:, 1, 1] = c, -s, s, c
    rotations[:, 2, 2] = 1.0
    effectors = np.arange(n) % 2
    return ContactSequence(rng.normal(size=(n, 3)), rotations, effectors, ((0, 1), *((k,) for k in range(2, n))),
                           (0, 1), (n - 2, n - 1), 1.0, np.full(n, -1))


def test_stack_appended_after_a_query_converts_the_new_quaternions() -> None:
    rng = np.random.default_rng(5)
    sequences = [_sequence(rng, int(rng.integers(3, 9))) for _ in range(9)]
    query = _sequence(rng, 6)
    stack = SequenceStack(sequences[:4])
    assert np.array_equal(stack.distances(query), hausdorff_to_many(query, sequences[:4]))
    for sequence in sequences[4:]:
        stack.append(sequence)
    assert np.array_equal(stack.distances(query), hausdorff_to_many(query, sequences))
