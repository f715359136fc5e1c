"""Typed state extensions: what a strategy computed for a search state, declared, read back and documented.

A strategy that attaches data to the states it produces or checks (a joint
configuration solved by a kinematics checker, the CoM state predicted by a
dynamics model, later capturability counts) declares one
:class:`StateExtension` per kind of datum in its class attribute
``extensions`` (see :class:`clamber.interfaces.Strategy`). The declaration
says

* the value's type (checked on every :meth:`State.attach
  <clamber.model.types.State.attach>`),
* whether the value is part of the state's search key (two states with the
  same stance and last mover but different values are then different graph
  nodes; the value must then be attached before the search first asks for the
  key), and how it enters the key,
* how it is written into the plan document (SPEC §2): per stance, as fields of
  that stance's entry (``com``, ``com_velocity``), and/or once per plan, as a
  top-level block named after the extension, from the values along the plan.

``clamber plugins`` lists every strategy's extensions, and
:func:`clamber.testing.check_state_extensions` holds a strategy to its
declaration. The CoM state (:data:`COM_STATE`) is the core's own: every
chapter that reasons about momentum (Ch. VI dynamics, Ch. VII capturability)
reads and writes the same key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Generic, Hashable, Mapping, Sequence, TypeVar

import numpy as np

from clamber.model.geometry import FloatArray

T = TypeVar("T")

STANCE_FIELDS_RESERVED = ("contacts",)


@dataclass(frozen=True, eq=False)
class StateExtension(Generic[T]):
    """A typed key under which a strategy attaches a value to a :class:`~clamber.model.types.State`.

    Extensions compare by identity: declare each once, at module level, and
    import it where the value is read.

    Attributes
    ----------
    name
        Unique identifier (``snake_case``); also the top-level key of the plan block.
    type
        Type of the value; :meth:`State.attach` refuses anything else.
    description
        One line: what the value is, with its units and frame.
    in_key
        Whether the value is part of the state's search key (duplicate detection).
    key
        For an ``in_key`` extension: the hashable identity of a value (e.g.
        rounded to the resolution two values count as the same at).
    stance_fields
        ``value -> {field: JSON value}``: the SPEC §2 fields this value
        contributes to its stance's entry in the plan document (``None``: none).
    plan_block
        ``values -> JSON value``: a top-level plan block named :attr:`name` from
        the values of the plan's states, first to last (``None`` where a state
        has no value); ``None``: no block.
    """

    name: str
    type: type
    description: str
    in_key: bool = False
    key: Callable[[Any], Hashable] | None = None
    stance_fields: Callable[[Any], Mapping[str, Any]] | None = None
    plan_block: Callable[[Sequence[Any]], Any] | None = None

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"state extension name {self.name!r} is not an identifier")
        if self.in_key and self.key is None:
            raise ValueError(f"state extension {self.name!r} is part of the search key but has no key function")

    @property
    def documented(self) -> tuple[str, ...]:
        """Where the value appears in the plan document: ``stances`` and/or the top-level block."""
        return tuple(where for where, f in (("stances", self.stance_fields), (f"block {self.name!r}", self.plan_block))
                     if f is not None)

    def describe(self) -> str:
        """One line for ``clamber plugins``: name, type, key membership, where it is written, what it is."""
        places = " and ".join(self.documented) or "not written"
        key = "search key" if self.in_key else "not in the key"
        return f"{self.name}: {self.type.__name__}, {key}, plan: {places} — {self.description}"


def _vector(values: FloatArray) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float).reshape(-1)]


@dataclass(frozen=True, eq=False)
class CentroidalState:
    """The robot's centroidal state: CoM position ``com`` (m) and velocity ``com_velocity`` (m/s), world frame."""

    com: FloatArray
    com_velocity: FloatArray

    def __post_init__(self) -> None:
        com, velocity = np.asarray(self.com, dtype=float), np.asarray(self.com_velocity, dtype=float)
        for name, value in (("com", com), ("com_velocity", velocity)):
            if value.shape != (3,) or not math.isfinite(value[0] + value[1] + value[2]):
                raise ValueError(f"CentroidalState.{name} must be 3 finite numbers, got {value!r}")
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "com_velocity", velocity)


COM_STATE: StateExtension[CentroidalState] = StateExtension(
    "com_state", CentroidalState,
    "CoM position (m) and velocity (m/s), world frame, the robot is in when this stance is reached",
    stance_fields=lambda s: {"com": _vector(s.com), "com_velocity": _vector(s.com_velocity)})


__all__ = ["COM_STATE", "CentroidalState", "StateExtension"]
