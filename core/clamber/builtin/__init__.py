"""Built-in strategies of the core, registered through the same hooks as any plugin."""
from __future__ import annotations

from clamber.builtin.pfs import Pfs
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
