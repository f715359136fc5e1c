"""Core value types: surfaces, environments, contacts, stances, states, actions.

All are immutable, except the typed values strategies attach to a state
(:mod:`clamber.model.extensions`); the search types (contacts, stances,
states, transitions) are slotted classes immutable by contract rather than
frozen dataclasses, for speed (:class:`_Slotted`). Poses are world-frame; a contact frame has its z axis on the
surface normal (out of the surface) and, for feet, its x axis towards the toes
(SPEC §2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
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
class MeshObstacle:
    """A triangle-mesh obstacle (SPEC §1 extension): what is no contact surface but still blocks the robot.

    ``vertices`` (n×3, m) and ``triangles`` (t×3 vertex indices) in the world
    frame; ``index`` is the entry's position in the document's ``obstacles``
    list (``obstacles[index]``), by which validation names it.
    """

    index: int
    vertices: FloatArray
    triangles: np.ndarray

    @property
    def lower(self) -> FloatArray:
        return np.asarray(self.vertices).min(axis=0)

    @property
    def upper(self) -> FloatArray:
        return np.asarray(self.vertices).max(axis=0)

    @property
    def closed(self) -> bool:
        """Whether every edge is shared by exactly two triangles (watertight: the mesh bounds a solid).

        Vertices are compared by position (to 1 nm), so an STL's unshared vertices count as shared.
        """
        _, ids = np.unique(np.round(np.asarray(self.vertices, dtype=float), 9), axis=0, return_inverse=True)
        ids = np.asarray(ids).reshape(-1)[np.asarray(self.triangles)]
        edges = np.sort(ids[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        return bool(np.all(counts == 2))

    def triangles_corners(self) -> FloatArray:
        """The corners (t×3×3, m) of every triangle."""
        return np.asarray(self.vertices, dtype=float)[np.asarray(self.triangles)]


@dataclass(frozen=True)
class Disturbance:
    """A region of CoM positions where pushes are sampled (Ch. VII, Eq. 7.2).

    ``distribution`` is the optional ``(center, size)`` box of momentum
    changes the samples represent (uniform); each sample then weighs the
    probability of its Voronoi cell (``clamber_capturability.disturbances``).
    Without it the samples share ``probability`` evenly.
    """

    center: FloatArray
    size: FloatArray
    samples: FloatArray
    probability: float
    distribution: tuple[FloatArray, FloatArray] | None = None


@dataclass(frozen=True)
class Goal:
    """Goal region: reached when the feet mid-point is within ``radius`` (m) of ``position``."""

    position: FloatArray
    radius: float


class _Slotted:
    """Base of the search value types: plain ``__slots__`` classes, immutable by contract.

    The constructor sets every attribute; nothing else assigns to them except
    the caches a type fills on first use (a key, a yaw, a heading). They are
    not frozen dataclasses because the transition model builds some hundred
    contacts, stances, states and transitions per expansion, and a frozen
    dataclass (or any ``__setattr__`` guard) costs about twice as much per
    object as plain slot assignments (issue 10).
    """

    __slots__ = ()


class Contact(_Slotted):
    """One end effector in contact: pose ``T_world_contact`` and the surface it lies on.

    Parameters
    ----------
    end_effector, position, rotation, surface
        The end effector, its world position (m), ``R_world_contact`` and the
        index of its surface.
    identity
        :attr:`identity` when the caller computed it already (the transition
        model quantises a whole batch of candidates at once); computed on first
        use otherwise.
    """

    __slots__ = ("end_effector", "position", "rotation", "surface", "_identity", "_yaw")

    def __init__(self, end_effector: str, position: FloatArray, rotation: FloatArray, surface: int,
                 identity: tuple[int, ...] | None = None) -> None:
        self.end_effector = end_effector
        self.position = position
        self.rotation = rotation
        self.surface = surface
        self._identity = identity
        self._yaw = None

    def __reduce__(self) -> tuple[Any, ...]:
        return (Contact, (self.end_effector, self.position, self.rotation, self.surface))

    def __repr__(self) -> str:
        return (f"Contact({self.end_effector!r}, position={self.position.tolist()}, "
                f"surface={self.surface})")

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
        """Rotation about world Z (rad) of the contact's x axis (θ in Eq. 3.1), computed once."""
        if self._yaw is None:
            self._yaw = yaw_of(self.rotation)
        return self._yaw  # type: ignore[return-value]

    def key(self, resolution: float = 1e-3) -> tuple[int, ...]:
        """Hashable identity up to ``resolution`` (m / rad) for duplicate-state detection."""
        if resolution == 1e-3:
            return self.identity
        return contact_keys(self.surface, self.position, self.rotation, resolution)

    @property
    def identity(self) -> tuple[int, ...]:
        """:meth:`key` at 1 mm / 1 mrad, computed once."""
        if self._identity is None:
            self._identity = contact_keys(self.surface, self.position, self.rotation, 1e-3)
        return self._identity  # type: ignore[return-value]


def contact_keys(surfaces: Any, positions: FloatArray, rotations: FloatArray,
                 resolution: float = 1e-3) -> Any:
    """Quantised contact identities: ``(surface, position, x axis, z axis)`` in units of ``resolution``.

    Vectorised: ``surfaces`` (m,), ``positions`` (m, 3) and ``rotations``
    (m, 3, 3) give a list of m tuples; a single contact (an int, (3,) and
    (3, 3)) gives its tuple. This is :meth:`Contact.key`; the transition model
    calls it once per expansion for all its candidates.
    """
    positions = np.asarray(positions)
    single = positions.ndim == 1
    positions = positions.reshape(-1, 3)
    rotations = np.asarray(rotations).reshape(-1, 3, 3)
    values = np.concatenate([positions, rotations[:, :, 0], rotations[:, :, 2]], axis=1)
    rows = np.empty((len(values), 10), dtype=np.int64)
    rows[:, 0] = surfaces
    rows[:, 1:] = np.round(values / resolution)
    keys = list(map(tuple, rows.tolist()))
    return keys[0] if single else keys


class Stance(_Slotted):
    """The set of end effectors in contact; always holds both feet (SPEC §2).

    ``contacts`` is ordered as :data:`END_EFFECTORS`. The key, the feet
    mid-point and the heading are computed once (a stance is immutable).
    """

    __slots__ = ("contacts", "_key", "_midpoint", "_heading")

    def __init__(self, contacts: Mapping[str, Contact]) -> None:
        self.contacts = {ee: contacts[ee] for ee in END_EFFECTORS if ee in contacts}
        self._key = None
        self._midpoint = None
        self._heading = None

    @classmethod
    def _ordered(cls, contacts: dict[str, Contact]) -> "Stance":
        """A stance of ``contacts`` already in :data:`END_EFFECTORS` order (no copy, no reordering)."""
        stance = object.__new__(cls)
        stance.contacts = contacts
        stance._key = None
        stance._midpoint = None
        stance._heading = None
        return stance

    def __reduce__(self) -> tuple[Any, ...]:
        return (Stance, (self.contacts,))

    def __repr__(self) -> str:
        return f"Stance({list(self.contacts.values())!r})"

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
        if resolution != 1e-3:
            return tuple((ee, c.key(resolution)) for ee, c in self.contacts.items())
        if self._key is None:
            self._key = tuple((ee, c.identity) for ee, c in self.contacts.items())
        return self._key  # type: ignore[return-value]

    def replace(self, contact: Contact) -> "Stance":
        """This stance with ``contact`` added or moved."""
        if contact.end_effector in self.contacts:  # moved: the order is kept
            return Stance._ordered({**self.contacts, contact.end_effector: contact})
        return Stance({**self.contacts, contact.end_effector: contact})

    def without(self, end_effector: str) -> "Stance":
        """This stance with ``end_effector`` lifted (the support set of a transition)."""
        return Stance._ordered({ee: c for ee, c in self.contacts.items() if ee != end_effector})

    @property
    def feet_midpoint(self) -> FloatArray:
        """Mean position (m) of the two feet: the point the goal region tests (read-only array)."""
        if self._midpoint is None:
            mid = 0.5 * (self.contacts[LEFT_FOOT].position + self.contacts[RIGHT_FOOT].position)
            mid.flags.writeable = False
            self._midpoint = mid
        return self._midpoint  # type: ignore[return-value]

    @property
    def heading(self) -> float:
        """Robot orientation (rad): the circular mean of the feet yaws (d_θ of Eq. 3.2)."""
        if self._heading is None:
            a, b = self.contacts[LEFT_FOOT].yaw, self.contacts[RIGHT_FOOT].yaw
            self._heading = math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))
        return self._heading  # type: ignore[return-value]

    def torso_pose(self, z_offset: float) -> FloatArray:
        """Approximate torso pose ``[x, y, z, roll, pitch, yaw]`` of Eq. 3.1."""
        mid = self.feet_midpoint
        return np.array([mid[0], mid[1], mid[2] + z_offset, 0.0, 0.0, self.heading])


@dataclass(frozen=True)
class Action:
    """One transition: which end effector does what (SPEC §2 ``transitions``)."""

    end_effector: str
    type: ActionType


class State(_Slotted):
    """A search state: a stance, the last moved end effector, and the typed values strategies attached.

    ``last_moved`` enforces Ch. III §3.2: the same end effector never moves twice
    in a row. Strategies attach what they computed for a state (a joint
    configuration, the CoM state a dynamics model predicts, …) under the
    :class:`~clamber.model.extensions.StateExtension` keys they declare, with
    :meth:`attach` (on a state they produce or check) or :meth:`with_value` (a
    copy); :meth:`get` reads a value back. Values of ``in_key`` extensions are
    part of :meth:`key`; the others are not. The key is computed once: after
    that no ``in_key`` value may change.
    """

    __slots__ = ("stance", "last_moved", "values", "_key")

    def __init__(self, stance: Stance, last_moved: str | None = None,
                 values: Mapping["StateExtension[Any]", Any] | None = None) -> None:
        self.stance = stance
        self.last_moved = last_moved
        if values:
            values = dict(values)
            for extension, value in values.items():
                _check_value(extension, value)
            self.values = values
        else:
            self.values = {}
        self._key = None

    def __reduce__(self) -> tuple[Any, ...]:
        return (State, (self.stance, self.last_moved, self.values))

    def __repr__(self) -> str:
        return f"State({self.stance!r}, last_moved={self.last_moved!r})"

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
        if extension.in_key and self._key is not None:
            raise RuntimeError(f"state extension {extension.name!r} is part of the search key, "
                               "and this state's key was already taken: attach it before the search sees the state")
        self.values[extension] = value  # type: ignore[index]

    def with_value(self, extension: "StateExtension[T]", value: "T") -> "State":
        """A copy of this state with ``extension`` set to ``value``."""
        return State(self.stance, self.last_moved, {**self.values, extension: value})

    def key(self) -> tuple[Any, ...]:
        """Identity for duplicate detection: the stance, the last mover and the ``in_key`` values."""
        if self._key is None:
            keyed = [(e.name, e.key(v)) for e, v in self.values.items() if e.in_key]  # type: ignore[misc]
            key = (self.stance.key(), self.last_moved, *sorted(keyed)) if keyed else \
                (self.stance.key(), self.last_moved)
            self._key = key
        return self._key  # type: ignore[return-value]


def _check_value(extension: "StateExtension[Any]", value: Any) -> None:
    if not isinstance(value, extension.type):
        raise TypeError(f"state extension {extension.name!r} holds {extension.type.__name__}, "
                        f"got {type(value).__name__}")


class Transition(_Slotted):
    """A candidate edge ``parent → child`` produced by a transition model.

    ``support`` may be given when the caller has it (the transition model
    shares one support stance among all candidates moving the same end
    effector); it is computed on first use otherwise.
    """

    __slots__ = ("parent", "action", "child", "_support")

    def __init__(self, parent: State, action: Action, child: State, support: Stance | None = None) -> None:
        self.parent = parent
        self.action = action
        self.child = child
        self._support = support

    def __reduce__(self) -> tuple[Any, ...]:
        return (Transition, (self.parent, self.action, self.child))

    def __repr__(self) -> str:
        return f"Transition({self.action.type.value} {self.action.end_effector})"

    @property
    def contact(self) -> Contact | None:
        """The new contact (None for ``break``)."""
        ee = self.action.end_effector
        return self.child.stance.contacts.get(ee) if self.action.type is not ActionType.BREAK else None

    @property
    def support(self) -> Stance:
        """Contacts held during the transition: the parent stance minus the moving end effector."""
        if self._support is None:
            self._support = self.parent.stance.without(self.action.end_effector)
        return self._support  # type: ignore[return-value]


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
    mesh_obstacles: tuple[MeshObstacle, ...] = ()
    """The ``obstacles`` entries given as triangle meshes (``obstacles`` holds the boxes)."""

    def reached_goal(self, stance: Stance) -> bool:
        """Whether the feet mid-point is within the goal radius (3-D distance)."""
        return bool(np.linalg.norm(stance.feet_midpoint - self.goal.position) <= self.goal.radius)
