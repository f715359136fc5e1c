"""The typed state-extension contract, run against every registered strategy (its ``extensions`` declaration)."""
from __future__ import annotations

import pytest

from clamber import testing
from clamber.registry import build_registry

REGISTRY = build_registry()
GROUPS = ("transition", "feasibility", "edge_cost", "heuristic")


@pytest.fixture(scope="module")
def context():  # type: ignore[no-untyped-def]
    return testing.small_context()


@pytest.mark.parametrize("group,name", [(g, n) for g in GROUPS for n in REGISTRY.names(g)])
def test_state_extensions_contract(group: str, name: str, context) -> None:  # type: ignore[no-untyped-def]
    """A strategy attaches exactly the extensions it declares (none for most), typed and documentable."""
    testing.check_state_extensions(REGISTRY.get(group, name).cls, context)


def short_walk(context, second: float = 0.4):  # type: ignore[no-untyped-def]
    """The scene's start stance and two steps forward (0.2 m, then ``second`` ahead of the start)."""
    import numpy as np

    from clamber.model.types import Action, ActionType, Contact

    stances, actions = [context.environment.start], []
    for ee, ahead in (("right_foot", 0.2), ("left_foot", second)):
        contact = context.environment.start[ee]
        moved = Contact(ee, contact.position + np.array([ahead, 0.0, 0.0]), contact.rotation, contact.surface)
        stances.append(stances[-1].replace(moved))
        actions.append(Action(ee, ActionType.MOVE))
    return stances, actions


@pytest.mark.parametrize("name", REGISTRY.names("motion_generator"))
def test_motion_generator_contract(name: str, context) -> None:  # type: ignore[no-untyped-def]
    """Every registered motion generator keeps clamber.testing.check_motion_generator's contract on a short walk
    and on one whose second step lands 1.6 m ahead (out of reach: a failure with its transition and reason)."""
    generator = REGISTRY.build("motion_generator", {"name": name}, context)
    testing.check_motion_generator(generator, *short_walk(context))
    testing.check_motion_generator(generator, *short_walk(context, second=1.6))
