"""Built-in strategies of the core, registered through the same hooks as any plugin.

They make the core a complete quasi-static planner (Ch. III): the searches
(ANA*, A*, weighted A*), the PFS planner, the foot/palm transition model, the
Eq. 3.2 distance edge cost, the Eq. 3.3 / 6.7 heuristics and the quasi-static
checker. They live in the core because everything they need (static balance,
collision, the environment index) is the core's own, and so that
``pip install clamber`` alone plans; the learned and whole-body chapters are
plugins with their own heavy dependencies.
"""
from __future__ import annotations

from clamber.builtin.distance.cost import DistanceCost
from clamber.builtin.distance.dijkstra import DijkstraGrid
from clamber.builtin.distance.euclidean import Euclidean
from clamber.builtin.distance.foothold import FootholdGrid
from clamber.builtin.pfs import Pfs
from clamber.builtin.quasistatic.checker import QuasiStatic
from clamber.builtin.transition import ContactProjection
from clamber.hookspecs import hookimpl
from clamber.search import AnaStar, AStar, WeightedAStar


@hookimpl
def clamber_search_algorithms():  # type: ignore[no-untyped-def]
    return {"ana_star": AnaStar, "astar": AStar, "weighted_astar": WeightedAStar}


@hookimpl
def clamber_transition_models():  # type: ignore[no-untyped-def]
    return {"contact_projection": ContactProjection}


@hookimpl
def clamber_planners():  # type: ignore[no-untyped-def]
    return {"pfs": Pfs}


@hookimpl
def clamber_edge_costs():  # type: ignore[no-untyped-def]
    return {"distance": DistanceCost}


@hookimpl
def clamber_heuristics():  # type: ignore[no-untyped-def]
    return {"euclidean": Euclidean, "dijkstra_grid": DijkstraGrid, "foothold_grid": FootholdGrid}


@hookimpl
def clamber_feasibility_checkers():  # type: ignore[no-untyped-def]
    return {"quasistatic": QuasiStatic}


@hookimpl
def clamber_surface_sources():  # type: ignore[no-untyped-def]
    from clamber.surfaces.readers import BUILTIN_SOURCES

    return dict(BUILTIN_SOURCES)
