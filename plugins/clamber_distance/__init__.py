"""clamber_distance: distance-based edge cost and heuristics (Ch. III, VI §6.4, VII §7.7.3).

Provides the edge cost of Eq. 3.2, the Euclidean heuristic of Eq. 3.3 and the
SE(2)-grid Dijkstra heuristic of Eq. 6.7 / 7.8.
"""
from __future__ import annotations

from clamber.hookspecs import hookimpl
from clamber_distance.cost import DistanceCost
from clamber_distance.dijkstra import DijkstraGrid
from clamber_distance.euclidean import Euclidean


@hookimpl
def clamber_edge_costs():  # type: ignore[no-untyped-def]
    return {"distance": DistanceCost}


@hookimpl
def clamber_heuristics():  # type: ignore[no-untyped-def]
    return {"euclidean": Euclidean, "dijkstra_grid": DijkstraGrid}
