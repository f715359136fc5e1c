"""Eq. 4.2 contact distance and Eq. 4.3 symmetric Hausdorff distance (clamber_library.distance)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from clamber.testing.library import brute_force_distance, jitter_plan, stepping_problem
from clamber_library.distance import (
    W_ROTATION,
    SequenceStack,
    contact_distances,
    hausdorff,
    hausdorff_to_many,
    pairwise_hausdorff,
)
from clamber_library.sequence import ContactSequence, aligned_sequence


def random_sequence(rng: np.random.Generator, n: int, effectors: int = 4) -> ContactSequence:
    return ContactSequence(rng.uniform(-1.0, 1.0, (n, 3)), Rotation.random(n, random_state=rng).as_matrix(),
                           rng.integers(0, effectors, n), ((0, 1),), (0, 1), (0, 1), 0.0, np.full(n, -1))


def loop_hausdorff(a: ContactSequence, b: ContactSequence) -> float:
    """Eq. 4.3 by a double loop over contact pairs, Eq. 4.2 written out per pair."""
    def eta(i: int, j: int) -> float:
        if a.effectors[i] != b.effectors[j]:
            return math.inf
        return (math.dist(a.positions[i], b.positions[j])
                + W_ROTATION * (1.0 - min(1.0, abs(float(np.dot(a.quaternions[i], b.quaternions[j]))))))

    forward = max(min(eta(i, j) for j in range(len(b))) for i in range(len(a)))
    backward = max(min(eta(i, j) for i in range(len(a))) for j in range(len(b)))
    return max(forward, backward)


def test_contact_distance_is_eq_4_2():
    rotation = Rotation.from_euler("z", 0.4).as_matrix()
    a = ContactSequence(np.zeros((1, 3)), np.eye(3)[None], np.array([0]), ((0,),), (0, 0), (0, 0), 0.0, np.zeros(1))
    b = ContactSequence(np.array([[0.3, 0.4, 0.0]]), rotation[None], np.array([0]), ((0,),), (0, 0), (0, 0), 0.0,
                        np.zeros(1))
    eta = contact_distances(a.positions, a.quaternions, a.effectors, b.positions, b.quaternions, b.effectors)
    assert eta[0, 0] == pytest.approx(0.5 + 0.5 * (1.0 - math.cos(0.2)), abs=1e-12)
    other = contact_distances(a.positions, a.quaternions, a.effectors, b.positions, b.quaternions, b.effectors + 1)
    assert other[0, 0] == math.inf


def test_hausdorff_equals_a_double_loop_on_random_sequences():
    rng = np.random.default_rng(0)
    for _ in range(30):
        a, b = random_sequence(rng, int(rng.integers(2, 9)), 2), random_sequence(rng, int(rng.integers(2, 9)), 2)
        assert hausdorff(a, b) == pytest.approx(loop_hausdorff(a, b), abs=1e-12)


def test_hausdorff_is_symmetric_and_zero_only_on_identical_sequences():
    rng = np.random.default_rng(1)
    for _ in range(20):
        a, b = random_sequence(rng, 6, 1), random_sequence(rng, 5, 1)
        assert hausdorff(a, b) == hausdorff(b, a)
        assert hausdorff(a, a) == 0.0
        assert hausdorff(a, b) > 0.0
    # one contact moved 3 mm (far from the others): the distance is exactly that
    _, plan = stepping_problem(3, steps=5)
    seq, _ = aligned_sequence(plan.stances)
    moved_positions = seq.positions.copy()
    moved_positions[-3] += [0.0, 0.003, 0.0]
    moved = ContactSequence(moved_positions, seq.rotations, seq.effectors, seq.stance_contacts, seq.start_feet,
                            seq.goal_feet, seq.length, seq.surfaces)
    assert hausdorff(seq, moved) == pytest.approx(0.003, abs=1e-12)


def test_hausdorff_is_infinite_across_different_end_effectors():
    _, walk = stepping_problem(1, steps=5)
    _, with_palm = stepping_problem(1, steps=5, palm=True)
    a, b = aligned_sequence(walk.stances)[0], aligned_sequence(with_palm.stances)[0]
    assert hausdorff(a, b) == math.inf == hausdorff(b, a)


def test_vectorised_distance_agrees_with_the_contract_checks_brute_force():
    plans = [stepping_problem(seed, steps=4 + seed % 3, palm=seed == 4)[1] for seed in range(6)]
    plans.append(jitter_plan(plans[0], 0.05))
    for a in plans:
        for b in plans:
            expected = brute_force_distance(a, b)
            got = hausdorff(aligned_sequence(a.stances)[0], aligned_sequence(b.stances)[0])
            assert got == pytest.approx(expected, abs=1e-9) if math.isfinite(expected) else got == math.inf


def test_one_against_many_and_pairwise_match_the_pairs():
    rng = np.random.default_rng(2)
    sequences = [random_sequence(rng, int(rng.integers(2, 8)), 2) for _ in range(12)]
    query = random_sequence(rng, 5, 2)
    many = hausdorff_to_many(query, sequences)
    assert many.shape == (12,)
    assert np.array_equal(many, [hausdorff(query, s) for s in sequences])
    stack = SequenceStack(sequences[:5])
    for s in sequences[5:]:
        stack.append(s)
    assert np.array_equal(stack.distances(query), many)
    matrix = pairwise_hausdorff(sequences)
    assert np.array_equal(matrix, matrix.T) and np.all(np.diag(matrix) == 0.0)
    assert np.array_equal(matrix, [[hausdorff(a, b) if a is not b else 0.0 for b in sequences] for a in sequences])
    assert np.array_equal(pairwise_hausdorff(stack, sequences), matrix)
    assert SequenceStack().distances(query).shape == (0,)
