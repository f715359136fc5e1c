"""The order in which RA tries the candidates of Alg. 3: clusters interleaved, a few members at a time.

Alg. 3 (§4.5.2) ranks the clusters by their representative's Ξ and tries a
cluster's members (by their own Ξ) before the next cluster's. Members of one
cluster are one way through the environment — their diameter is at most
d_max = 0.5 (§4.4.2) — and where that way is blocked (a step whose every
placement within the repair radius collides or leaves its surface), all of
them fail, one repair after the other: on the test environments of Ch. IV's
family RA spent most of its time repairing the tens of members of a leading
cluster that then failed, while the plan it found came from a later cluster.

:func:`interleaved_order` keeps Alg. 3's ranking of the clusters and of the
members within each, and visits the clusters round robin, ``patience``
members at a time: the first ``patience`` members of every cluster, in the
clusters' order, then the next ``patience`` of every cluster, and so on. It is
a permutation of the candidates, so a library is exhausted only when every
candidate was tried, as with Alg. 3's order; ``patience = 0`` is Alg. 3's
order itself. (Tuned on ``random_surfaces`` seeds 100060–100079, disjoint
from the benchmark's 100000–100029, by replaying every candidate's recorded
adaptation and repair time in each order: the median CPU time spent before
the first plan, on the 16 seeds RA solves, was 0.56 s in Alg. 3's order and
0.30 / 0.31 / 0.40 s with ``patience`` 1 / 2 / 3; with the dead ends of
:mod:`clamber_library.planner` as well, 0.14 / 0.13 / 0.15 s, and a 75th
percentile of 0.68 / 0.20 / 0.24 s; see docs/plugins/library.md for the
benchmark.)
"""
from __future__ import annotations

from typing import Sequence


def interleaved_order(clusters: Sequence[int], patience: int) -> list[int]:
    """Candidate indices with the clusters visited round robin, ``patience`` members at a time.

    Parameters
    ----------
    clusters
        The cluster id of each candidate, in Alg. 3's order (a cluster's members need not be
        contiguous: a cluster's place in the round is that of its first candidate, its members keep
        their order).
    patience
        Members of one cluster tried before the next cluster's turn; 0: Alg. 3's order unchanged.

    Returns
    -------
    A permutation of ``range(len(clusters))``.

    Raises
    ------
    ValueError
        A negative ``patience``.
    """
    if patience < 0:
        raise ValueError(f"patience must be >= 0, got {patience}")
    if patience == 0:
        return list(range(len(clusters)))
    members: dict[int, list[int]] = {}
    for index, cluster in enumerate(clusters):
        members.setdefault(int(cluster), []).append(index)
    order: list[int] = []
    depth = 0
    while len(order) < len(clusters):
        for group in members.values():   # in the order of each cluster's first candidate
            order.extend(group[depth:depth + patience])
        depth += patience
    return order


__all__ = ["interleaved_order"]
