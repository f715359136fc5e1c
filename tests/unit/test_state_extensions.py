"""Typed state extensions (clamber.model.extensions): attach, key, plan document, and their contract check."""
from __future__ import annotations

import json
from typing import Sequence

import numpy as np
import pytest

from clamber.builtin.quasistatic.checker import QuasiStatic
from clamber.formats.plan import write_extensions
from clamber.model.extensions import COM_STATE, CentroidalState, StateExtension
from clamber.model.types import State, Transition
from clamber.testing import check_state_extensions, small_context

LABEL = StateExtension("label", str, "a test label", in_key=True, key=lambda v: v,
                       plan_block=lambda values: [v for v in values])
SHADOW = StateExtension("shadow", CentroidalState, "writes the same stance fields as COM_STATE",
                        stance_fields=lambda s: {"com": [0.0, 0.0, 0.0]})


@pytest.fixture(scope="module")
def context():  # type: ignore[no-untyped-def]
    return small_context()


def test_values_are_typed_and_copies_keep_the_original(context) -> None:  # type: ignore[no-untyped-def]
    state = State(context.environment.start)
    with pytest.raises(TypeError, match="state extension 'com_state' holds CentroidalState, got ndarray"):
        state.attach(COM_STATE, np.zeros(3))
    with pytest.raises(ValueError, match="com must be 3 finite numbers"):
        CentroidalState([0.0, np.nan, 1.0], [0.0, 0.0, 0.0])
    moved = state.with_value(COM_STATE, CentroidalState([0.1, 0.0, 0.9], [0.5, 0.0, 0.0]))
    assert state.get(COM_STATE) is None and moved.get(COM_STATE).com_velocity[0] == 0.5  # type: ignore[union-attr]
    assert moved.key() == state.key()                       # COM_STATE is not part of the search key


def test_an_in_key_value_separates_states_and_must_come_before_the_key(context) -> None:  # type: ignore[no-untyped-def]
    a, b = State(context.environment.start), State(context.environment.start)
    a.attach(LABEL, "left")
    b.attach(LABEL, "right")
    assert a.key() != b.key() and a.key() == State(context.environment.start, values={LABEL: "left"}).key()
    with pytest.raises(RuntimeError, match="'label' is part of the search key"):
        a.attach(LABEL, "changed")
    with pytest.raises(ValueError, match="has no key function"):
        StateExtension("bad", int, "in the key without a key", in_key=True)


def _document(states: Sequence[State]) -> dict:  # type: ignore[type-arg]
    return {"stances": [{"contacts": {}} for _ in states]}


def test_the_plan_document_gets_stance_fields_and_plan_blocks(context) -> None:  # type: ignore[no-untyped-def]
    start = State(context.environment.start, values={LABEL: "start"})
    end = State(context.environment.start, values={COM_STATE: CentroidalState([1, 2, 3], [4, 5, 6])})
    document = _document([start, end])
    write_extensions(document, [start, end])
    assert document["stances"][0] == {"contacts": {}}
    assert document["stances"][1] == {"contacts": {}, "com": [1.0, 2.0, 3.0], "com_velocity": [4.0, 5.0, 6.0]}
    assert document["label"] == ["start", None]
    json.dumps(document, allow_nan=False)


def test_two_extensions_may_not_write_the_same_field(context) -> None:  # type: ignore[no-untyped-def]
    state = State(context.environment.start, values={COM_STATE: CentroidalState([1, 2, 3], [0, 0, 0]),
                                                     SHADOW: CentroidalState([0, 0, 0], [0, 0, 0])})
    with pytest.raises(ValueError, match=r"writes stances\[0\].com, which extension '(com_state|shadow)' writes"):
        write_extensions(_document([state]), [state])
    contacts = StateExtension("contacts_writer", str, "", stance_fields=lambda v: {"contacts": v})
    state = State(context.environment.start, values={contacts: "x"})
    with pytest.raises(ValueError, match="which the stance itself writes"):
        write_extensions(_document([state]), [state])


class _Undeclared(QuasiStatic):
    """Attaches a value it does not declare."""

    def reject(self, transitions: Sequence[Transition]) -> list[str | None]:
        for t in transitions:
            t.child.attach(LABEL, "sneaky")
        return super().reject(transitions)


class _DeclaredNeverAttached(QuasiStatic):
    extensions = (COM_STATE,)


def test_the_contract_check_holds_a_strategy_to_its_declaration(context) -> None:  # type: ignore[no-untyped-def]
    check_state_extensions(QuasiStatic, context)
    with pytest.raises(AssertionError, match="attached undeclared extension 'label'"):
        check_state_extensions(_Undeclared, context)
    with pytest.raises(AssertionError, match="declares 'com_state' but attached it to no state"):
        check_state_extensions(_DeclaredNeverAttached, context)
