"""Lazy Alg. 3 candidates of ``plan_library=sqlite`` (:class:`clamber_library.library.RetrievedCandidates`).

``data/library_alg3_order.json`` holds the candidates the shipped library gives
for four test environments (``random_surfaces`` seeds 100000, 100002, 100003,
100006; and 100002 with ``cluster_order=representative``): per candidate
``[plan id, cluster, Ξ, (x, y, z, θ), a contact position of its last stance]``.
The lazy candidates gave exactly the order and values that ``candidates()`` gave
when it still built every plan at once (commit 47e0edb, on the library shipped
then); the file was recorded again from the lazy candidates when the shipped
library was rebuilt with the whole-body IK check (``kinematics=true``). The lazy
candidates must keep that order and those values.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from clamber.interfaces import PlanningContext
from clamber.model.robot import load_robot
from clamber.scenes import load_scene
from clamber_library.library import RetrievedCandidates, SqliteConfig, SqlitePlanLibrary

RECORDED = json.loads((Path(__file__).parent / "data" / "library_alg3_order.json").read_text())


@pytest.fixture(scope="module")
def robot():  # type: ignore[no-untyped-def]
    return load_robot("talos")


@pytest.mark.parametrize("key", sorted(RECORDED))
def test_lazy_candidates_keep_the_recorded_alg3_order(key: str, robot) -> None:  # type: ignore[no-untyped-def]
    seed, order = key.split("/")
    environment = load_scene("random_surfaces", int(seed))
    library = SqlitePlanLibrary(SqliteConfig(cluster_order=order), PlanningContext(environment, robot))
    candidates = library.candidates(environment)
    recorded = RECORDED[key]
    assert isinstance(candidates, RetrievedCandidates)
    assert len(candidates) == len(recorded)
    assert candidates.plan_ids == [r[0] for r in recorded]
    for k in (0, 1, len(recorded) // 2, len(recorded) - 1):   # plans built out of order, on demand
        plan_id, cluster, score, transform, position = recorded[k]
        got = candidates[k]
        assert (got.plan_id, got.cluster) == (plan_id, cluster)
        assert got.score == pytest.approx(score, abs=1e-8)
        np.testing.assert_allclose(got.transform, transform, atol=1e-8)
        last = got.plan.stances[-1]
        np.testing.assert_allclose(last[next(iter(last.end_effectors))].position, position, atol=1e-8)
        assert got.plan.provenance["retrieved"]["plan_id"] == plan_id
    everything = list(candidates)
    assert [c.plan_id for c in everything] == [r[0] for r in recorded]
    assert [c.cluster for c in everything] == [r[1] for r in recorded]
    np.testing.assert_allclose([c.score for c in everything], [r[2] for r in recorded], atol=1e-8)
    np.testing.assert_allclose([c.transform for c in everything], [r[3] for r in recorded], atol=1e-8)
    assert candidates[-1] is everything[-1] and candidates[1:3] == everything[1:3]
    with pytest.raises(IndexError):
        candidates[len(recorded)]
