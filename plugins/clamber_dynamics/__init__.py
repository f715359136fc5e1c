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

from typing import Sequence

from clamber.errors import InputError
from clamber.hookspecs import hookimpl
from clamber_dynamics.planner import DynamicsChecker, DynamicsCost, PfsDynamic

USAGE = {"datagen": "clamber datagen dynamics [n=..] [shards=..] [out=..] [seed=..] [workers=..]",
         "train": "clamber train dynamics [data=..] [out=..] [epochs=..]"}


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


def _dispatch(command: str):  # type: ignore[no-untyped-def]
    def run(argv: Sequence[str]) -> int:
        if not argv or argv[0] != "dynamics":
            raise InputError(f"usage: {USAGE[command]} (models: dynamics)")
        if command == "datagen":
            from clamber_dynamics.datagen import main
        else:
            from clamber_dynamics.train import main
        return main(list(argv[1:]))

    return run


@hookimpl
def clamber_commands():  # type: ignore[no-untyped-def]
    return {"datagen": _dispatch("datagen"), "train": _dispatch("train")}
