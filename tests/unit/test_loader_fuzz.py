"""Property test of the environment loader: whatever the document, the result is an
:class:`Environment` or an :class:`InputError` with a one-line message — never another exception
(and never a hang: huge coordinates must not make the spatial index rasterise forever).
"""
from __future__ import annotations

import copy
import math
from typing import Any

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from clamber.errors import InputError
from clamber.formats.environment import TOP_KEYS, environment_from_document
from clamber.model.types import Environment

# numpy's divide-by-zero / overflow warnings mean a polygon slipped past validation
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def valid_document() -> dict:
    return {
        "format": "clamber.environment/1",
        "name": "fuzz",
        "friction": 0.5,
        "surfaces": [
            {"vertices": [[-1, -1, 0], [3, -1, 0], [3, 1, 0], [-1, 1, 0]], "kind": "ground"},
            {"vertices": [[0, 0.6, 0], [3, 0.6, 0], [3, 0.6, 2], [0, 0.6, 2]], "kind": "wall", "friction": 0.7},
            {"vertices": [[3.2, -1, 0.1], [4, -1, 0.1], [4, 1, 0.1]], "kind": "any"},
        ],
        "start": {"left_foot": {"position": [0, 0.1, 0], "quaternion": [0, 0, 0, 1]},
                  "right_foot": {"position": [0, -0.1, 0], "quaternion": [0, 0, 0, 1]},
                  "left_hand": {"position": [1.0, 0.6, 1.0], "quaternion": [0.7071068, 0, 0, 0.7071068]}},
        "goal": {"position": [2.0, 0, 0], "radius": 0.2},
        "obstacles": [{"center": [2, -0.5, 1], "size": [0.2, 0.2, 0.2], "quaternion": [0, 0, 0, 1]}],
        "disturbances": [{"region": {"center": [1, 0, 0.9], "size": [1, 1, 0.5]},
                          "samples": [[0, 60.0, 0], [0, -60.0, 0]], "probability": 0.01}],
    }


SPECIAL_NUMBERS = st.sampled_from([0, -0, 1, -1, 0.5, 1e-12, 1e-320, 1e6, 1e7, 1e300, 1e308, -1e308,
                                   2 ** 63, 2 ** 1000, 10 ** 400, math.nan, math.inf, -math.inf, True, False])
SCALARS = (st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True, allow_infinity=True)
           | st.text(max_size=6) | SPECIAL_NUMBERS)
KEYS = st.text(max_size=6) | st.sampled_from(sorted(TOP_KEYS) + ["vertices", "kind", "friction", "position",
                                                                  "quaternion", "radius", "left_foot"]) \
    | st.integers(-3, 3)       # YAML allows non-text keys
JSON_VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=5)
                           | st.dictionaries(KEYS, inner, max_size=4), max_leaves=12)
VALUES = JSON_VALUES | SPECIAL_NUMBERS | st.lists(SPECIAL_NUMBERS, min_size=2, max_size=5) \
    | st.lists(st.lists(SPECIAL_NUMBERS | st.floats(-3, 3), min_size=3, max_size=3), max_size=6)

OPERATIONS = ("drop", "replace", "shuffle", "duplicate", "truncate", "add_key", "nudge")


def containers(value: Any, path: tuple = ()) -> list[tuple]:
    """Paths of every dict and list inside ``value`` (including the root)."""
    found = [path]
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, (dict, list)):
                found += containers(item, path + (key,))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            if isinstance(item, (dict, list)):
                found += containers(item, path + (i,))
    return found


def at(document: Any, path: tuple) -> Any:
    for key in path:
        document = document[key]
    return document


def mutate(document: dict, data: st.DataObject) -> None:
    target = at(document, data.draw(st.sampled_from(containers(document)), label="path"))
    operation = data.draw(st.sampled_from(OPERATIONS), label="operation")
    keys = list(target) if isinstance(target, dict) else list(range(len(target)))
    if operation == "add_key":
        if isinstance(target, dict):
            target[data.draw(KEYS, label="key")] = data.draw(VALUES, label="value")
        else:
            target.insert(data.draw(st.integers(0, len(target)), label="at"), data.draw(VALUES, label="value"))
        return
    if not keys:
        return
    key = data.draw(st.sampled_from(keys), label="key")
    if operation == "drop":
        del target[key]
    elif operation == "replace":
        target[key] = data.draw(VALUES, label="value")
    elif operation == "shuffle" and isinstance(target, list):
        target[:] = data.draw(st.permutations(target), label="permutation")
    elif operation == "duplicate" and isinstance(target, list):
        target.insert(key, copy.deepcopy(target[key]))
    elif operation == "truncate" and isinstance(target, list):
        del target[key:]
    elif operation == "nudge" and isinstance(target[key], (int, float)) and not isinstance(target[key], bool):
        target[key] = target[key] + data.draw(st.sampled_from([1e-9, 1e-3, 0.004, 0.006, 0.1, -1.0, 1e9]),
                                              label="delta")


def check(document: Any) -> None:
    try:
        result = environment_from_document(document, source="fuzz.yaml")
    except InputError as exc:
        message = str(exc)
        assert "\n" not in message
        assert message.startswith("fuzz.yaml: ")
        assert len(message) < 2000, message[:200]
        return
    assert isinstance(result, Environment)
    assert isinstance(result.sha256, str) and len(result.sha256) == 64


def _set(path: tuple, value: Any):
    def apply(document: dict) -> dict:
        at(document, path[:-1])[path[-1]] = value
        return document
    return apply


# Crashes found while writing this test (each was a TypeError, OverflowError or a hang before the fix)
REGRESSIONS = {
    "int key in an obstacle (canonical JSON could not sort the keys)": _set(("obstacles", 0, 1), "x"),
    "mixed keys in a disturbance": _set(("disturbances", 0, "extra"), {1: 2, "a": 3}),
    "int too large for a float": _set(("surfaces", 0, "vertices", 0, 0), 2 ** 5000),
    "int with more digits than repr allows": _set(("friction",), 10 ** 5000),
    "1e308 coordinates (SVD of inf hung)": _set(("surfaces", 2, "vertices"), [[0, 0, 0], [1e308, 0, 0], [1e308, 1e308, 0]]),
    "1e5 m surface (the grid rasterised 1e11 cells)": _set(("surfaces", 2, "vertices"), [[0, 0, 0], [1e5, 0, 0], [1e5, 1e5, 0]]),
    "obstacles not a list": _set(("obstacles",), 3),
    "disturbances a number": _set(("disturbances",), 1.5),
}


@pytest.mark.parametrize("name", sorted(REGRESSIONS))
def test_regressions(name):
    check(REGRESSIONS[name](valid_document()))


def test_the_unmutated_document_loads():
    env = environment_from_document(valid_document(), source="fuzz.yaml")
    assert len(env.surfaces) == 3 and "left_hand" in env.start


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_documents_load_or_raise_input_error(data):
    document = valid_document()
    for _ in range(data.draw(st.integers(1, 4), label="mutations")):
        mutate(document, data)
    check(document)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(document={"format": "clamber.environment/1", "surfaces": [], 1: None})
@example(document={"format": "clamber.environment/1", "friction": 2 ** 5000})
@given(document=st.dictionaries(st.sampled_from(sorted(TOP_KEYS)) | KEYS, VALUES, max_size=8)
       | JSON_VALUES)
def test_random_documents_load_or_raise_input_error(document):
    if isinstance(document, dict) and document.get("format") is None and len(document) % 2:
        document["format"] = "clamber.environment/1"     # get past the format check half the time
    check(document)
