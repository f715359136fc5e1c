"""Core value types: surfaces, environments, contacts, stances, states, actions.

All are immutable, except the typed values strategies attach to a state
(:mod:`clamber.model.extensions`). Poses are world-frame; a contact frame has its z axis on the
surface normal (out of the surface) and, for feet, its x axis towards the toes
(SPEC §2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from enum import Enum
from typing import TYPE_CHECKING, Any, Iterator, Mapping, TypeVar

import numpy as np

from clamber.model.geometry import (
    FloatArray,
    matrix_to_quaternion,
    polygon_halfplanes,
    quaternion_to_matrix,
    yaw_of,
)

if TYPE_CHECKING:
    from clamber.model.extensions import StateExtension
    from clamber.model.spatial import SurfaceIndex

T = TypeVar("T")

LEFT_FOOT, RIGHT_FOOT, LEFT_HAND, RIGHT_HAND = "left_foot", "right_foot", "left_hand", "right_hand"
FEET: tuple[str, str] = (LEFT_FOOT, RIGHT_FOOT)
HANDS: tuple[str, str] = (LEFT_HAND, RIGHT_HAND)
END_EFFECTORS: tuple[str, ...] = FEET + HANDS
SURFACE_KINDS = ("ground", "wall", "any")


class ActionType(str, Enum):
    """What one transition does (SPEC §2): move a contact, add a palm, break a palm."""

    MOVE = "move"
    ADD = "add"
    BREAK = "break"


@dataclass(frozen=True, eq=False)
class Surface:
    """A convex planar contact polygon.

    Attributes
    ----------
    index
        Position in the environment's surface list (the ``surface`` of a contact).
    vertices
        World-frame vertices (n×3), counter-clockwise seen from the contact side.
    normal
        Unit normal (right-hand rule on the vertex order), pointing into free space.
    rotation
        ``R_world_surface``: columns are the surface frame's x, y and z = normal.
    origin
        Surface frame origin (the vertex centroid), world frame (m).
    vertices_2d
        Vertices in the surface frame's x–y plane (n×2), counter-clockwise.
    halfplanes
        ``(A, b)`` with ``A p <= b`` for points ``p`` of the polygon in the surface frame.
    friction
        Coulomb coefficient μ.
    kind
        ``ground``, ``wall`` or ``any`` (a hint for the transition model).
    """

    index: int
    vertices: FloatArray
    normal: FloatArray
    rotation: FloatArray
    origin: FloatArray
    vertices_2d: FloatArray
    halfplanes: tuple[FloatArray, FloatArray]
    friction: float
    kind: str = "any"

    @staticmethod
    def from_vertices(index: int, vertices: FloatArray, friction: float, kind: str = "any") -> "Surface":
        """Build a surface from CCW world vertices (validation is the loader's job)."""
        from clamber.model.geometry import newell_normal

        vertices = np.asarray(vertices, dtype=float)
        normal = newell_normal(vertices)
        normal /= np.linalg.norm(normal)
        origin = vertices.mean(axis=0)
        x_axis = vertices[1] - vertices[0]
        x_axis -= normal * float(x_axis @ normal)
        x_axis /= np.linalg.norm(x_axis)
        rotation = np.column_stack([x_axis, np.cross(normal, x_axis), normal])
        local = (vertices - origin) @ rotation
        vertices_2d = local[:, :2].copy()
        return Surface(index, vertices, normal, rotation, origin, vertices_2d,
                       polygon_halfplanes(vertices_2d), float(friction), kind)

    @property
    def area(self) -> float:
        """Polygon area (m²)."""
        x, y = self.vertices_2d[:, 0], self.vertices_2d[:, 1]
        return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))

    @property
    def tilt(self) -> float:
        """Angle (rad) between the normal and world +Z."""
        return math.acos(float(np.clip(self.normal[2], -1.0, 1.0)))

    def to_local(self, points: FloatArray) -> FloatArray:
        """World points (…×3) in the surface frame."""
        return (np.asarray(points) - self.origin) @ self.rotation

    def signed_distance(self, points: FloatArray) -> FloatArray:
        """Signed distance (m) of world points from the surface plane, positive on the free side."""
        return (np.asarray(points) - self.origin) @ self.normal

    def inside_margin(self, points: FloatArray) -> FloatArray:
        """How far (m) each world point's projection lies inside the polygon (negative: outside)."""
        local = self.to_local(points)[..., :2]
        a, b = self.halfplanes
        return -np.max(local @ a.T - b, axis=-1)


@dataclass(frozen=True)
class Box:
    """An oriented box obstacle: centre (m), full size (m), quaternion ``[x, y, z, w]``."""

    center: FloatArray
    size: FloatArray
    quaternion: FloatArray

    @property
    def rotation(self) -> FloatArray:
        return quaternion_to_matrix(self.quaternion)


@dataclass(frozen=True)
class Disturbance:
    """A region of CoM positions where pushes are sampled (Ch. VII, Eq. 7.2)."""

    center: FloatArray
    size: FloatArray
    samples: FloatArray
    probability: float


@dataclass(frozen=True)
class Goal:
    """Goal region: reached when the feet mid-point is within ``radius`` (m) of ``position``."""

    position: FloatArray
    radius: float


@dataclass(frozen=True, eq=False)
class Contact:
    """One end effector in contact: pose ``T_world_contact`` and the surface it lies on."""

    end_effector: str
    position: FloatArray
    rotation: FloatArray
    surface: int

    @staticmethod
    def from_quaternion(end_effector: str, position: Any, quaternion: Any, surface: int) -> "Contact":
        return Contact(end_effector, np.asarray(position, dtype=float),
                       quaternion_to_matrix(np.asarray(quaternion, dtype=float)), int(surface))

    @property
    def quaternion(self) -> FloatArray:
        return matrix_to_quaternion(self.rotation)

    @property
    def normal(self) -> FloatArray:
        return self.rotation[:, 2]

    @property
    def yaw(self) -> float:
        """Rotation about world Z (rad) of the contact's x axis (θ in Eq. 3.1)."""
        return yaw_of(self.rotation)

    def key(self, resolution: float = 1e-3) -> tuple[int, ...]:
        """Hashable identity up to ``resolution`` (m / rad) for duplicate-state detection."""
        if resolution == 1e-3:
            return self.identity
        return self._key(resolution)

    @cached_property
    def identity(self) -> tuple[int, ...]:
        """:meth:`key` at 1 mm / 1 mrad, computed once."""
        return self._key(1e-3)

    def _key(self, resolution: float) -> tuple[int, ...]:
        values = np.concatenate([self.position, self.rotation[:, 0], self.rotation[:, 2]])
        return (self.surface, *np.round(values / resolution).astype(np.int64).tolist())


@dataclass(frozen=True, eq=False)
class Stance:
    """The set of end effectors in contact; always holds both feet (SPEC §2)."""

    contacts: Mapping[str, Contact]

    def __post_init__(self) -> None:
        ordered = {ee: self.contacts[ee] for ee in END_EFFECTORS if ee in self.contacts}
        object.__setattr__(self, "contacts", ordered)

    def __getitem__(self, end_effector: str) -> Contact:
        return self.contacts[end_effector]

    def __contains__(self, end_effector: object) -> bool:
        return end_effector in self.contacts

    def __iter__(self) -> Iterator[Contact]:
        return iter(self.contacts.values())

    def __len__(self) -> int:
        return len(self.contacts)

    @property
    def end_effectors(self) -> tuple[str, ...]:
        return tuple(self.contacts)

    def key(self, resolution: float = 1e-3) -> tuple[Any, ...]:
        return tuple((ee, c.key(resolution)) for ee, c in self.contacts.items())

    def replace(self, contact: Contact) -> "Stance":
        """This stance with ``contact`` added or moved."""
        return Stance({**self.contacts, contact.end_effector: contact})

    def without(self, end_effector: str) -> "Stance":
        """This stance with ``end_effector`` lifted (the support set of a transition)."""
        return Stance({ee: c for ee, c in self.contacts.items() if ee != end_effector})

    @property
    def feet_midpoint(self) -> FloatArray:
        """Mean position (m) of the two feet: the point the goal region tests."""
        return 0.5 * (self.contacts[LEFT_FOOT].position + self.contacts[RIGHT_FOOT].position)

    @property
    def heading(self) -> float:
        """Robot orientation (rad): the circular mean of the feet yaws (d_θ of Eq. 3.2)."""
        a, b = self.contacts[LEFT_FOOT].yaw, self.contacts[RIGHT_FOOT].yaw
        return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))

    def torso_pose(self, z_offset: float) -> FloatArray:
        """Approximate torso pose ``[x, y, z, roll, pitch, yaw]`` of Eq. 3.1."""
        mid = self.feet_midpoint
        return np.array([mid[0], mid[1], mid[2] + z_offset, 0.0, 0.0, self.heading])


@dataclass(frozen=True)
class Action:
    """One transition: which end effector does what (SPEC §2 ``transitions``)."""

    end_effector: str
    type: ActionType


@dataclass(frozen=True, eq=False)
class State:
    """A search state: a stance, the last moved end effector, and the typed values strategies attached.

    ``last_moved`` enforces Ch. III §3.2: the same end effector never moves twice
    in a row. Strategies attach what they computed for a state (a joint
    configuration, the CoM state a dynamics model predicts, …) under the
    :class:`~clamber.model.extensions.StateExtension` keys they declare, with
    :meth:`attach` (on a state they produce or check) or :meth:`with_value` (a
    copy); :meth:`get` reads a value back. Values of ``in_key`` extensions are
    part of :meth:`key`; the others are not.
    """

    stance: Stance
    last_moved: str | None = None
    values: Mapping["StateExtension[Any]", Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        values = dict(self.values)
        for extension, value in values.items():
            _check_value(extension, value)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "_keyed", False)

    def get(self, extension: "StateExtension[T]") -> "T | None":
        """The value attached under ``extension``, or ``None``."""
        return self.values.get(extension)  # type: ignore[return-value]

    def attach(self, extension: "StateExtension[T]", value: "T") -> None:
        """Attach (or replace) the value of ``extension`` on this state.

        Raises
        ------
        TypeError
            ``value`` is not of the extension's declared type.
        RuntimeError
            ``extension`` is part of the search key and the key was already taken.
        """
        _check_value(extension, value)
        if extension.in_key and self._keyed:  # type: ignore[attr-defined]
            raise RuntimeError(f"state extension {extension.name!r} is part of the search key, "
                               "and this state's key was already taken: attach it before the search sees the state")
        self.values[extension] = value  # type: ignore[index]

    def with_value(self, extension: "StateExtension[T]", value: "T") -> "State":
        """A copy of this state with ``extension`` set to ``value``."""
        return State(self.stance, self.last_moved, {**self.values, extension: value})

    def key(self) -> tuple[Any, ...]:
        """Identity for duplicate detection: the stance, the last mover and the ``in_key`` values."""
        object.__setattr__(self, "_keyed", True)
        keyed = [(e.name, e.key(v)) for e, v in self.values.items() if e.in_key]  # type: ignore[misc]
        if not keyed:
            return (self.stance.key(), self.last_moved)
        return (self.stance.key(), self.last_moved, *sorted(keyed))


def _check_value(extension: "StateExtension[Any]", value: Any) -> None:
    if not isinstance(value, extension.type):
        raise TypeError(f"state extension {extension.name!r} holds {extension.type.__name__}, "
                        f"got {type(value).__name__}")


@dataclass(frozen=True, eq=False)
class Transition:
    """A candidate edge ``parent → child`` produced by a transition model."""

    parent: State
    action: Action
    child: State

    @property
    def contact(self) -> Contact | None:
        """The new contact (None for ``break``)."""
        ee = self.action.end_effector
        return self.child.stance.contacts.get(ee) if self.action.type is not ActionType.BREAK else None

    @property
    def support(self) -> Stance:
        """Contacts held during the transition: the parent stance minus the moving end effector."""
        return self.parent.stance.without(self.action.end_effector)


@dataclass
class Environment:
    """A validated environment (SPEC §1) with its spatial index.

    ``document`` is the whole environment as read, so a plan can embed it;
    ``sha256`` is the hash of the file's bytes (or of the canonical JSON for a
    generated scene).
    """

    name: str
    surfaces: tuple[Surface, ...]
    start: Stance
    goal: Goal
    obstacles: tuple[Box, ...]
    disturbances: tuple[Disturbance, ...]
    friction: float
    document: dict[str, Any]
    sha256: str
    source: str
    index: "SurfaceIndex"

    def reached_goal(self, stance: Stance) -> bool:
        """Whether the feet mid-point is within the goal radius (3-D distance)."""
        return bool(np.linalg.norm(stance.feet_midpoint - self.goal.position) <= self.goal.radius)
