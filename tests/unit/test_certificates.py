"""The exact shortcuts of the static-equilibrium test (clamber.physics.certificates) against an independent LP."""
from __future__ import annotations

import numpy as np

from clamber.physics.certificates import separated, vertical_support
from clamber.physics.statics import contact_patch, is_static_equilibrium

from .test_statics import exact_lp_feasible, patches_of, random_com, random_contacts


def test_certificates_are_proofs_and_decide_most_stances() -> None:
    rng = np.random.default_rng(11)
    accepted = rejected = 0
    n = 400
    for _ in range(n):
        contacts = random_contacts(rng)
        com = random_com(rng, contacts)
        patches = patches_of(contacts)
        exact = exact_lp_feasible(contacts, com)
        feasible = vertical_support(patches, com)
        infeasible = separated(patches, com, float(patches[0].centroid[2]), 1e-5)
        assert not (feasible and not exact), "vertical-support certificate accepted an infeasible CoM"
        assert not (infeasible and exact), "tipping certificate rejected a feasible CoM"
        assert is_static_equilibrium(patches, com) == exact
        accepted += feasible
        rejected += infeasible
    assert accepted > 0.3 * n and rejected > 0.05 * n          # both shortcuts do their share


def test_vertical_support_needs_the_com_strictly_inside() -> None:
    flat = np.eye(3)
    patches = [contact_patch(np.array([0.0, 0.1, 0.0]), flat, (0.2, 0.1), 0.5),
               contact_patch(np.array([0.0, -0.1, 0.0]), flat, (0.2, 0.1), 0.5)]
    assert vertical_support(patches, np.array([0.05, 0.0]))
    assert not vertical_support(patches, np.array([0.1, 0.0]))        # on the hull's edge: no proof
    assert not vertical_support(patches, np.array([0.3, 0.0]))
    assert separated(patches, np.array([0.3, 0.0]), 0.0, 1e-5)        # 0.2 m beyond the toes
    assert not separated(patches, np.array([0.09, 0.0]), 0.0, 1e-5)
