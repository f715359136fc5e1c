"""The contact-projection transition model of Ch. III §3.2 (Fig. 3.1).

Foot steps are a discrete set relative to the standing foot, placed in the XY
plane and projected along world Z onto the highest surface below or above
(Fig. 3.1 middle). Palm contacts are found by ray-casting from the shoulder
points of the approximate torso pose of Eq. 3.1 (Fig. 3.1 right). Palms can be
added, moved and broken; the end effector that moved last never moves again
straight away.

An expansion is computed as array operations over all its candidates (issue
10): one vertical projection of every step of both feet, the contact frames
and the footprint snapping of all projected steps at once, one batched cast of
every palm ray, and the contact identities quantised together; only the
:class:`~clamber.model.types.Transition` objects the interface hands on are
built one by one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from clamber.model.geometry import frame_from_normal_up, rectangle_corners
from clamber.interfaces.base import StrategyConfig
from clamber.interfaces.transition_model import TransitionModel
from clamber.interfaces.options import option
from clamber.model.types import (
    FEET,
    HANDS,
    LEFT_FOOT,
    Action,
    ActionType,
    Contact,
    Stance,
    State,
    Transition,
    contact_keys,
)


@dataclass
class ContactProjectionConfig(StrategyConfig):
    """Options of the Fig. 3.1 transition model.

    The default foot set is 7 × 3 × 3 = 63 steps (the 57-step model of Fig. 3.1
    in spirit): forward offsets ``step_x`` (m) and lateral offsets ``step_y``
    (m, towards the moving foot's side) in the standing foot's frame, and
    heading changes ``step_yaw_deg``.

    Attributes
    ----------
    step_height_max
        Largest rise or drop (m) a projected foot may land at relative to the
        standing foot; higher or lower surfaces under the same XY are skipped.
    palms
        Whether palm contacts are planned at all.
    palm_azimuth_deg, palm_elevation_deg
        Ray directions from each shoulder: azimuth from the torso's lateral
        axis towards its front (deg), elevation from horizontal (deg).
    palm_ray_length
        Ray length (m); ``None`` uses the robot's palm reach.
    snap_max
        Footprint snapping (m): a projected foot whose footprint sticks out of
        its surface is slid inside it, in the surface plane, by at most this
        much (0 disables). On rubble most projected steps overhang an edge by a
        few centimetres; snapping keeps the step set small without losing them.
    """

    name: str = "contact_projection"
    step_x: list[float] = field(default_factory=lambda: [-0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4])
    step_y: list[float] = field(default_factory=lambda: [0.18, 0.24, 0.30])
    step_yaw_deg: list[float] = field(default_factory=lambda: [-20.0, 0.0, 20.0])
    step_height_max: float = option(0.3, ge=0)
    palms: bool = True
    palm_azimuth_deg: list[float] = field(default_factory=lambda: [0.0, 30.0, 60.0])
    palm_elevation_deg: list[float] = field(default_factory=lambda: [-20.0, 0.0, 20.0])
    palm_ray_length: float | None = option(None, gt=0)
    snap_max: float = option(0.06, ge=0)


class ContactProjection(TransitionModel):
    """Foot steps by vertical projection and palm contacts by shoulder ray-casting (Fig. 3.1)."""

    Config = ContactProjectionConfig

    def __init__(self, config: ContactProjectionConfig, context) -> None:  # type: ignore[no-untyped-def]
        super().__init__(config, context)
        steps = [(x, y, math.radians(t)) for x in config.step_x for y in config.step_y
                 for t in config.step_yaw_deg]
        self._steps = np.array(steps, dtype=float).reshape(-1, 3)
        self._yaw_offsets = [math.radians(t) for t in config.step_yaw_deg]
        self._yaw_slot = np.tile(np.arange(len(config.step_yaw_deg)), len(config.step_x) * len(config.step_y))
        self._rays = {hand: self._ray_directions(hand) for hand in HANDS}
        robot = context.robot
        self._foot_corners = {f: rectangle_corners(robot.end_effectors[f].size) for f in FEET}
        self._ray_length = config.palm_ray_length or robot.reach.palm_distance[1]
        self._palm_frames: dict[int, np.ndarray] = {}   # surface index -> frame_from_normal_up(normal)
        self._actions = {(ee, kind): Action(ee, kind) for ee in (*FEET, *HANDS) for kind in ActionType}

    def stride_max(self) -> float:
        """The longest step offset ``hypot(step_x, step_y)`` plus ``snap_max`` (m).

        A foot lands at the standing foot plus one offset (vertical projection
        keeps XY), then snapping slides it in its surface plane by at most
        ``snap_max``, which moves it at most that much in XY.
        """
        config: ContactProjectionConfig = self.config  # type: ignore[assignment]
        offsets = np.hypot(self._steps[:, 0], self._steps[:, 1]) if len(self._steps) else np.zeros(1)
        return float(offsets.max()) + max(config.snap_max, 0.0)

    def _ray_directions(self, hand: str) -> np.ndarray:
        side = 1.0 if hand == "left_hand" else -1.0
        rays = []
        for az in self.config.palm_azimuth_deg:  # type: ignore[attr-defined]
            for el in self.config.palm_elevation_deg:  # type: ignore[attr-defined]
                a, e = math.radians(az), math.radians(el)
                # lateral axis rotated towards the front by the azimuth, in the torso frame
                rays.append([math.sin(a) * math.cos(e), side * math.cos(a) * math.cos(e), math.sin(e)])
        return np.array(rays)

    def candidates(self, state: State) -> list[Transition]:
        stance = state.stance
        out = self._foot_steps(state, [foot for foot in FEET if foot != state.last_moved])
        if not self.config.palms:  # type: ignore[attr-defined]
            return out
        hands = [hand for hand in HANDS if hand != state.last_moved]
        palms = self._palm_contacts(state, hands)
        for hand in hands:
            out.extend(palms[hand])
            if hand in stance:
                lifted = stance.without(hand)
                out.append(Transition(state, self._actions[hand, ActionType.BREAK], State(lifted, hand), lifted))
        return out

    def _foot_steps(self, state: State, feet: list[str]) -> list[Transition]:
        """Every step of ``feet`` (Fig. 3.1 middle), in step order per foot, duplicates and null moves dropped.

        All steps of all moving feet are projected, framed and snapped as one
        batch; a step whose identity (:attr:`Contact.identity`) repeats an
        earlier step of the same foot is dropped, and so is a step onto the
        pose the foot already holds (:func:`null_moves`): after a palm
        transition both feet may move, and the lattice step that placed a foot
        from the unchanged other foot would otherwise "move" it onto itself.
        """
        if not feet:
            return []
        stance = state.stance
        config: ContactProjectionConfig = self.config  # type: ignore[assignment]
        environment = self.context.environment
        index = environment.index
        count = len(self._steps)
        xs, ys, z_ref, cosines, sines = [], [], [], [], []
        for foot in feet:
            standing = stance[FEET[1] if foot == LEFT_FOOT else FEET[0]]
            side = 1.0 if foot == LEFT_FOOT else -1.0
            yaw = standing.yaw
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = self._steps[:, 0], side * self._steps[:, 1]
            xs.append(standing.position[0] + c * dx - s * dy)
            ys.append(standing.position[1] + s * dx + c * dy)
            z_ref.append(np.full(count, standing.position[2]))
            headings = [yaw + offset for offset in self._yaw_offsets]
            cosines.append(np.array([math.cos(h) for h in headings])[self._yaw_slot])
            sines.append(np.array([math.sin(h) for h in headings])[self._yaw_slot])
        x, y = np.concatenate(xs), np.concatenate(ys)
        found, heights = index.project_down_batch(np.column_stack([x, y]), np.concatenate(z_ref),
                                                  config.step_height_max)
        kept = np.flatnonzero(found >= 0)
        if not len(kept):
            return []
        surfaces = found[kept]
        rotations = frames_from_normals_and_headings(index.normals[surfaces], np.concatenate(cosines)[kept],
                                                     np.concatenate(sines)[kept])
        positions = np.column_stack([x[kept], y[kept], heights[kept]])
        mover = kept // count   # which of ``feet`` each kept step moves
        if config.snap_max > 0.0:
            corners = np.stack([self._foot_corners[foot] for foot in feet])
            positions = snap_inside(index, surfaces, positions, rotations, corners, mover, config.snap_max)
        held = [stance[foot] for foot in feet]
        null = null_moves(held, mover, surfaces, positions, rotations)
        identities = contact_keys(surfaces, positions, rotations)
        actions = [self._actions[foot, ActionType.MOVE] for foot in feet]
        supports = [stance.without(foot) for foot in feet]
        seen: list[set[tuple[int, ...]]] = [set() for _ in feet]
        contacts = stance.contacts
        out: list[Transition] = []
        # ``mover`` is sorted: the steps come out foot by foot, in step order
        for slot, identity, position, rotation, surface, still in zip(
                mover.tolist(), identities, list(positions), list(rotations), surfaces.tolist(), null.tolist()):
            if still or identity in seen[slot]:
                continue
            seen[slot].add(identity)
            foot = feet[slot]
            contact = Contact(foot, position, rotation, surface, identity)
            child = State(Stance._ordered({**contacts, foot: contact}), foot)
            out.append(Transition(state, actions[slot], child, supports[slot]))
        return out

    def _palm_contacts(self, state: State, hands: list[str]) -> dict[str, list[Transition]]:
        """The palm transitions of each of ``hands`` (Fig. 3.1 right), from one batched ray cast.

        Rays start at the shoulder points of the torso pose of Eq. 3.1; a hit
        whose contact key at 1 cm repeats an earlier hit of the same hand is
        dropped, and so is a hit on the contact the hand already holds
        (:func:`null_moves`; the shoulders stay put while only the other hand
        moves).
        """
        if not hands:
            return {}
        stance = state.stance
        robot = self.context.robot
        torso = stance.torso_pose(robot.torso_height)
        shoulders = robot.shoulder_points(torso)
        c, s = math.cos(torso[5]), math.sin(torso[5])
        rotation_z = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        rays = len(self._rays[hands[0]])
        directions = np.concatenate([self._rays[hand] @ rotation_z.T for hand in hands])
        origins = np.repeat(np.array([shoulders[hand] for hand in hands]), rays, axis=0)
        found, points, _ = self.context.environment.index.raycast_batch(origins, directions, self._ray_length)
        hit = np.flatnonzero(found >= 0)
        surfaces = found[hit].tolist()
        frames = [self._palm_frame(surface) for surface in surfaces]
        points = points[hit]
        rotations = np.array(frames).reshape(-1, 3, 3)
        slots = hit // rays
        held = [stance.contacts.get(hand) for hand in hands]
        null = null_moves(held, slots, np.asarray(surfaces, dtype=np.int64), points, rotations)
        coarse = contact_keys(surfaces, points, rotations, 1e-2)
        identities = contact_keys(surfaces, points, rotations)
        out: dict[str, list[Transition]] = {hand: [] for hand in hands}
        # a hit within the 1 cm key of the contact a hand holds is no new contact either
        seen: dict[str, set[tuple[int, ...]]] = {hand: set() for hand in hands}
        for hand, contact in zip(hands, held):
            if contact is not None:
                seen[hand].add(contact_keys(contact.surface, contact.position, contact.rotation, 1e-2))
        for j, slot in enumerate(slots.tolist()):
            hand = hands[slot]
            if null[j] or coarse[j] in seen[hand]:
                continue
            seen[hand].add(coarse[j])
            kind = ActionType.MOVE if hand in stance else ActionType.ADD
            contact = Contact(hand, points[j], frames[j], surfaces[j], identities[j])
            out[hand].append(Transition(state, self._actions[hand, kind], State(stance.replace(contact), hand)))
        return out

    def _palm_frame(self, surface: int) -> np.ndarray:
        """The palm frame on ``surface`` (:func:`frame_from_normal_up` of its normal), computed once, read-only."""
        frame = self._palm_frames.get(surface)
        if frame is None:
            frame = frame_from_normal_up(self.context.environment.surfaces[surface].normal)
            frame.flags.writeable = False
            self._palm_frames[surface] = frame
        return frame


#: A candidate within this distance (m) and rotation (each rotation-matrix entry) of the contact its end
#: effector holds is no move; the validator's "unchanged" (1 µm, 1 µrad) lies well inside it.
NULL_MOVE_TOLERANCE = 1e-3


def null_moves(held: list[Contact | None], slots: np.ndarray, surfaces: np.ndarray, positions: np.ndarray,
               rotations: np.ndarray) -> np.ndarray:
    """Which candidates put an end effector back onto the contact it holds, as a boolean ``(m,)`` mask.

    ``slots[i]`` indexes ``held`` (the contact of candidate ``i``'s end
    effector, ``None`` when it is free); a candidate is a null move when it
    lies on the same surface within :data:`NULL_MOVE_TOLERANCE` in position
    and in every entry of its rotation matrix.
    """
    null = np.zeros(len(slots), dtype=bool)
    for slot, contact in enumerate(held):
        if contact is None:
            continue
        mine = np.flatnonzero((slots == slot) & (surfaces == contact.surface))
        if not len(mine):
            continue
        near = (np.abs(positions[mine] - contact.position).max(axis=1) <= NULL_MOVE_TOLERANCE) \
            & (np.abs(rotations[mine] - contact.rotation).reshape(len(mine), 9).max(axis=1) <= NULL_MOVE_TOLERANCE)
        null[mine[near]] = True
    return null


def frames_from_normals_and_headings(normals: np.ndarray, cosines: np.ndarray, sines: np.ndarray) -> np.ndarray:
    """Contact frames (m, 3, 3): z = each normal, x as close as possible to each heading.

    The vectorised :func:`clamber.model.geometry.frame_from_normal_and_heading`
    (the same arithmetic, row by row), for headings given by their cosines and
    sines: x is ``(cos, sin, 0)`` projected onto the plane orthogonal to the
    normal, falling back to world +Z projected where that is degenerate, and
    y = z × x.
    """
    nx, ny, nz = normals[:, 0], normals[:, 1], normals[:, 2]
    scale = np.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / scale, ny / scale, nz / scale
    along = cosines * nx + sines * ny
    x0, x1, x2 = cosines - nx * along, sines - ny * along, -nz * along
    length = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    flat = length < 1e-6
    if flat.any():
        x0 = np.where(flat, -nx * nz, x0)
        x1 = np.where(flat, -ny * nz, x1)
        x2 = np.where(flat, 1.0 - nz * nz, x2)
        length = np.where(flat, np.sqrt(x0 * x0 + x1 * x1 + x2 * x2), length)
    x0, x1, x2 = x0 / length, x1 / length, x2 / length
    frames = np.empty((len(normals), 3, 3))
    frames[:, 0, 0], frames[:, 1, 0], frames[:, 2, 0] = x0, x1, x2
    frames[:, 0, 1], frames[:, 1, 1], frames[:, 2, 1] = ny * x2 - nz * x1, nz * x0 - nx * x2, nx * x1 - ny * x0
    frames[:, 0, 2], frames[:, 1, 2], frames[:, 2, 2] = nx, ny, nz
    return frames


def snap_inside(index, surfaces: np.ndarray, positions: np.ndarray, rotations: np.ndarray,  # type: ignore[no-untyped-def]
                corners: np.ndarray, footprint: np.ndarray, snap_max: float, iterations: int = 8) -> np.ndarray:
    """Slide footprints inside their surface polygons, in the surface planes, by at most ``snap_max`` (m).

    Vectorised over m footprints: ``surfaces`` (m,) indices into the
    :class:`~clamber.model.spatial.SurfaceIndex` ``index``, ``positions``
    (m, 3) and ``rotations`` (m, 3, 3) of the contacts, and footprint
    ``footprint[i]`` of the f footprints ``corners`` (f, k, 3), given in the
    contact frame. Each footprint is repeatedly moved back across its most
    violated polygon edge; one that no shift within ``snap_max`` makes fit
    keeps its original position (the footprint check then rejects it).

    Returns
    -------
    The snapped positions (m, 3), a new array.
    """
    count, shapes, points = len(positions), len(corners), corners.shape[1]
    # R @ corner for every contact and footprint in one matrix product: (m, 3, f, k) -> (m, k, 3)
    offsets = (rotations.reshape(-1, 3) @ corners.reshape(-1, 3).T).reshape(count, 3, shapes, points)
    offsets = offsets[np.arange(count), :, footprint].transpose(0, 2, 1) if shapes > 1 else \
        offsets[:, :, 0].transpose(0, 2, 1)
    surface_axes = index.rotations_xy[surfaces]                                  # (m, 3, 2)
    local = (offsets + (positions - index.origins[surfaces])[:, None, :]) @ surface_axes
    # slack of each corner past each edge (m, corners × edges), before any shift
    slack = (local @ index.local_at[surfaces] - index.local_b[surfaces][:, None, :])
    slack = slack.reshape(len(positions), slack.shape[1] * slack.shape[2])
    out = positions.copy()
    rows = np.flatnonzero(np.max(slack, axis=1) > 0.0)   # the footprints that stick out
    if not len(rows):
        return out
    a, slack = index.local_a[surfaces[rows]], slack[rows].reshape(len(rows), points, -1)   # (r, w, 2), (r, k, w)
    width = a.shape[1]
    shift = np.zeros((len(rows), 2))
    active = np.ones(len(rows), dtype=bool)    # still being slid
    fits = np.zeros(len(rows), dtype=bool)
    order = np.arange(len(rows))
    for _ in range(iterations):
        # a shift moves every corner alike: corner slack + shift · edge normal
        moved = (slack + (a @ shift[:, :, None]).transpose(0, 2, 1)).reshape(len(rows), -1)
        worst = np.argmax(moved, axis=1)
        violation = moved[order, worst]
        fits |= active & (violation <= 0.0)
        active &= violation > 0.0
        if not active.any():
            break
        shift[active] -= a[active, worst[active] % width] * (violation[active] + 1e-4)[:, None]
        active &= np.hypot(shift[:, 0], shift[:, 1]) <= snap_max
    else:
        moved = (slack + (a @ shift[:, :, None]).transpose(0, 2, 1)).reshape(len(rows), -1)
        fits |= active & (np.max(moved, axis=1) <= 0.0)
    snapped = rows[fits]
    out[snapped] += (surface_axes[snapped] @ shift[fits][:, :, None])[:, :, 0]
    return out
