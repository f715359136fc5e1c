"""clamber_library: Chapter IV's plan library — Retrieve and Adapt (RA).

A library is one SQLite file of aligned plans (Eq. 4.1) with its cluster
table; plans are compared by the symmetric Hausdorff distance (Eq. 4.3) under
the contact distance of Eq. 4.2, added by Alg. 2's novelty rule, clustered so
that every cluster's diameter is at most d_max, retrieved for a new
environment in Alg. 3's order (contact regions §4.5.1, Eqs. 4.4–4.8), adapted
by a motion generator found through the registry (``motion_generator=ces``
of the kinematics plugin), and raced against PFS (``planner=pfs_ra``).
"""
from __future__ import annotations

from clamber.hookspecs import hookimpl


@hookimpl
def clamber_config_searchpath():  # type: ignore[no-untyped-def]
    return ["pkg://clamber_library.conf"]


@hookimpl
def clamber_datasets():  # type: ignore[no-untyped-def]
    """The ``library`` data kind of ``clamber datagen`` / ``clamber train`` (:mod:`.datagen`)."""
    from clamber_library.datagen import LIBRARY_DATA

    return {"library": LIBRARY_DATA}


@hookimpl
def clamber_planners():  # type: ignore[no-untyped-def]
    """``planner=ra`` (Alg. 3, :mod:`.planner`) and ``planner=pfs_ra`` (PFS ∥ RA, :mod:`.race`)."""
    from clamber_library.planner import RetrieveAndAdapt
    from clamber_library.race import PfsRa

    return {"ra": RetrieveAndAdapt, "pfs_ra": PfsRa}


@hookimpl
def clamber_plan_libraries():  # type: ignore[no-untyped-def]
    """``plan_library=sqlite``: the SQLite plan library (:mod:`.library`)."""
    from clamber_library.library import SqlitePlanLibrary

    return {"sqlite": SqlitePlanLibrary}


@hookimpl
def clamber_commands():  # type: ignore[no-untyped-def]
    """``clamber library build|add|cluster|info|export`` (:mod:`.commands`)."""
    from clamber_library.commands import library_main

    return {"library": library_main}
