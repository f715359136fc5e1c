"""Distances between plans: Eq. 4.2's contact distance and Eq. 4.3's symmetric Hausdorff distance.

Both plans are aligned (§4.4.1, :func:`clamber_library.sequence.aligned_sequence`)
before they are compared. Every function here works on all contact pairs at
once (NumPy broadcasting): one plan against another, one plan against a whole
library (:class:`SequenceStack`, the novelty test of Alg. 2) and every pair of
a library (:func:`pairwise_hausdorff`, the clustering of §4.4.2).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from clamber_library.sequence import ContactSequence

W_ROTATION = 0.5
"""w_r of Eq. 4.2 (m): the weight of the orientation term."""
ROUNDING = 1e-12
"""|Q_i · Q_j| within this of 1 is 1: the same orientation, so identical sequences are exactly 0 apart."""


def contact_distances(positions_a: np.ndarray, quaternions_a: np.ndarray, effectors_a: np.ndarray,
                      positions_b: np.ndarray, quaternions_b: np.ndarray, effectors_b: np.ndarray,
                      w_rotation: float = W_ROTATION) -> np.ndarray:
    """η of Eq. 4.2 for every pair of contacts (n×m).

    η = |X_i − X_j| + w_r (1 − |Q_i · Q_j|), ∞ where the end effectors differ.
    """
    difference = positions_a[:, None, :] - positions_b[None, :, :]
    translation = np.sqrt(np.einsum("ijk,ijk->ij", difference, difference))
    alignment = np.abs(quaternions_a @ quaternions_b.T)
    alignment[alignment > 1.0 - ROUNDING] = 1.0  # a unit quaternion with itself: 1 up to rounding
    eta = translation + w_rotation * (1.0 - alignment)
    eta[effectors_a[:, None] != effectors_b[None, :]] = np.inf
    return eta


def sequence_contact_distances(a: ContactSequence, b: ContactSequence, w_rotation: float = W_ROTATION) -> np.ndarray:
    """η (Eq. 4.2) between every contact of ``a`` and every contact of ``b``."""
    return contact_distances(a.positions, a.quaternions, a.effectors, b.positions, b.quaternions, b.effectors,
                             w_rotation)


def hausdorff(a: ContactSequence, b: ContactSequence, w_rotation: float = W_ROTATION) -> float:
    """The symmetric Hausdorff distance of Eq. 4.3 under η: ``max(h(a, b), h(b, a))``.

    ``h(a, b) = max_{c ∈ a} min_{c' ∈ b} η(c, c')``; ∞ when a plan uses an
    end effector the other never does.
    """
    eta = sequence_contact_distances(a, b, w_rotation)
    return float(max(eta.min(axis=1).max(), eta.min(axis=0).max()))


class SequenceStack:
    """Many sequences' contacts in one set of arrays, for one-against-all distances (Alg. 2's test).

    The contacts of sequence ``j`` are rows ``offsets[j]:offsets[j + 1]``;
    :meth:`append` adds one sequence without rebuilding the others.
    """

    def __init__(self, sequences: Sequence[ContactSequence] = ()) -> None:
        self._positions = np.zeros((0, 3))
        self._quaternions = np.zeros((0, 4))
        self._effectors = np.zeros(0, dtype=np.int64)
        self._rows = 0
        self._starts: list[int] = []
        self._pending: list[tuple[int, ContactSequence]] = []   # (first row, sequence): quaternions not stacked yet
        for sequence in sequences:
            self.append(sequence)

    def __len__(self) -> int:
        return len(self._starts)

    def append(self, sequence: ContactSequence) -> None:
        """Add one sequence's contacts (the arrays grow by doubling: amortised O(its contacts)).

        Its quaternions are stacked now when the sequence has them already,
        else when :meth:`distances` first needs them, those of every such
        sequence appended since in one batch (a library read from its file is
        not converted one plan at a time).
        """
        rows = self._rows + len(sequence)
        if rows > len(self._positions):
            capacity = max(rows, 2 * len(self._positions), 64)
            self._positions = np.resize(self._positions, (capacity, 3))
            self._quaternions = np.resize(self._quaternions, (capacity, 4))
            self._effectors = np.resize(self._effectors, capacity)
        self._positions[self._rows:rows] = sequence.positions
        self._effectors[self._rows:rows] = sequence.effectors
        if "quaternions" in vars(sequence):   # computed already (the cached property)
            self._quaternions[self._rows:rows] = sequence.quaternions
        else:
            self._pending.append((self._rows, sequence))
        self._starts.append(self._rows)
        self._rows = rows

    def _stack_quaternions(self) -> None:
        """The quaternions of the pending sequences (as :attr:`ContactSequence.quaternions`), in one conversion."""
        if not self._pending:
            return
        rotations = np.concatenate([s.rotations for _, s in self._pending])
        if len(rotations):
            quaternions = Rotation.from_matrix(rotations).as_quat()
            quaternions = np.where(quaternions[:, 3:4] < 0, -quaternions, quaternions)
            done = 0
            for first, sequence in self._pending:
                self._quaternions[first:first + len(sequence)] = quaternions[done:done + len(sequence)]
                done += len(sequence)
        self._pending = []

    def distances(self, sequence: ContactSequence, w_rotation: float = W_ROTATION) -> np.ndarray:
        """Eq. 4.3 from ``sequence`` to every stacked sequence (m,), all contact pairs in one array."""
        if not self._starts:
            return np.zeros(0)
        self._stack_quaternions()
        rows, starts = self._rows, np.array(self._starts, dtype=np.int64)
        eta = contact_distances(sequence.positions, sequence.quaternions, sequence.effectors,
                                self._positions[:rows], self._quaternions[:rows], self._effectors[:rows], w_rotation)
        forward = np.minimum.reduceat(eta, starts, axis=1).max(axis=0)
        backward = np.maximum.reduceat(eta.min(axis=0), starts)
        return np.maximum(forward, backward)


def hausdorff_to_many(sequence: ContactSequence, sequences: Sequence[ContactSequence] | SequenceStack,
                      w_rotation: float = W_ROTATION) -> np.ndarray:
    """Eq. 4.3 from ``sequence`` to each of ``sequences`` (m,)."""
    stack = sequences if isinstance(sequences, SequenceStack) else SequenceStack(sequences)
    return stack.distances(sequence, w_rotation)


def pairwise_hausdorff(sequences: Sequence[ContactSequence] | SequenceStack, members: Sequence[ContactSequence] = (),
                       w_rotation: float = W_ROTATION) -> np.ndarray:
    """The symmetric m×m matrix of Eq. 4.3 distances (zero diagonal), one vectorised row per plan.

    ``sequences`` may be a :class:`SequenceStack` of the plans ``members``
    (both in the same order), so a library reuses the stack it keeps.
    """
    if isinstance(sequences, SequenceStack):
        stack, plans = sequences, list(members)
    else:
        stack, plans = SequenceStack(sequences), list(sequences)
    if len(plans) != len(stack):
        raise ValueError(f"{len(plans)} sequences for a stack of {len(stack)}")
    matrix = np.array([stack.distances(s, w_rotation) for s in plans]).reshape(len(plans), len(plans))
    matrix = np.maximum(matrix, matrix.T)
    np.fill_diagonal(matrix, 0.0)
    return matrix


__all__ = ["W_ROTATION", "SequenceStack", "contact_distances", "hausdorff", "hausdorff_to_many",
           "pairwise_hausdorff", "sequence_contact_distances"]
