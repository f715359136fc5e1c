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
