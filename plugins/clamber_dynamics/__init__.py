"""clamber_dynamics: learned centroidal dynamics for contact planning (Ch. VI).

Provides the §6.7 timing of the core's centroidal momentum optimizer (:mod:`.sequence`;
the optimizer is :mod:`clamber.physics.centroidal`), the transition categories and encodings of Fig. 6.4
(:mod:`.categories`), data generation and training (``clamber datagen
dynamics``, ``clamber train dynamics``), the per-category networks of
Fig. 6.5 (:mod:`.networks`, shipped for Talos in ``models/talos``), and for
the planner the checker ``dynamics``, the edge cost ``dynamics`` (Eq. 6.6)
and the planner ``pfs_dynamic`` (whole-sequence optimization of the anytime
solutions, latest first), with the preset ``experiment=ch6_dynamic``.
"""
from __future__ import annotations

from clamber.hookspecs import hookimpl
from clamber_dynamics.planner import DynamicsChecker, DynamicsCost, PfsDynamic

@hookimpl
def clamber_feasibility_checkers():  # type: ignore[no-untyped-def]
    return {"dynamics": DynamicsChecker}


@hookimpl
def clamber_edge_costs():  # type: ignore[no-untyped-def]
    return {"dynamics": DynamicsCost}


@hookimpl
def clamber_planners():  # type: ignore[no-untyped-def]
    return {"pfs_dynamic": PfsDynamic}


@hookimpl
def clamber_config_searchpath():  # type: ignore[no-untyped-def]
    return ["pkg://clamber_dynamics.conf"]


@hookimpl
def clamber_datasets():  # type: ignore[no-untyped-def]
    """The ``dynamics`` data kind of ``clamber datagen`` / ``clamber train`` (:mod:`.datagen`)."""
    from clamber_dynamics.datagen import DYNAMICS_DATA

    return {"dynamics": DYNAMICS_DATA}


@hookimpl
def clamber_evaluations():  # type: ignore[no-untyped-def]
    """``clamber evaluate dynamics``: the learned dynamics on fresh-seed data (:mod:`.evaluate`)."""
    from clamber_dynamics.evaluate import main

    return {"dynamics": main}
