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
    translation = np.linalg.norm(positions_a[:, None, :] - positions_b[None, :, :], axis=-1)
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
        self._positions = [s.positions for s in sequences]
        self._quaternions = [s.quaternions for s in sequences]
        self._effectors = [s.effectors for s in sequences]
        self._arrays: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self._positions)

    def append(self, sequence: ContactSequence) -> None:
        self._positions.append(sequence.positions)
        self._quaternions.append(sequence.quaternions)
        self._effectors.append(sequence.effectors)
        self._arrays = None

    def _stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if self._arrays is None:
            sizes = np.array([len(p) for p in self._positions], dtype=np.int64)
            starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
            self._arrays = (np.concatenate(self._positions), np.concatenate(self._quaternions),
                            np.concatenate(self._effectors), starts)
        return self._arrays

    def distances(self, sequence: ContactSequence, w_rotation: float = W_ROTATION) -> np.ndarray:
        """Eq. 4.3 from ``sequence`` to every stacked sequence (m,), all contact pairs in one array."""
        if not self._positions:
            return np.zeros(0)
        positions, quaternions, effectors, starts = self._stacked()
        eta = contact_distances(sequence.positions, sequence.quaternions, sequence.effectors,
                                positions, quaternions, effectors, w_rotation)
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
