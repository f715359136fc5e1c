"""The contact-projection transition model of Ch. III §3.2 (Fig. 3.1).

Foot steps are a discrete set relative to the standing foot, placed in the XY
plane and projected along world Z onto the highest surface below or above
(Fig. 3.1 middle). Palm contacts are found by ray-casting from the shoulder
points of the approximate torso pose of Eq. 3.1 (Fig. 3.1 right). Palms can be
added, moved and broken; the end effector that moved last never moves again
straight away.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from clamber.model.geometry import frame_from_normal_and_heading, frame_from_normal_up, rectangle_corners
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
    State,
    Transition,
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
        self._rays = {hand: self._ray_directions(hand) for hand in HANDS}
        robot = context.robot
        self._foot_corners = {f: rectangle_corners(robot.end_effectors[f].size) for f in FEET}
        self._ray_length = config.palm_ray_length or robot.reach.palm_distance[1]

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
        out: list[Transition] = []
        for foot in FEET:
            if foot != state.last_moved:
                out.extend(self._foot_steps(state, foot))
        if not self.config.palms:  # type: ignore[attr-defined]
            return out
        for hand in HANDS:
            if hand == state.last_moved:
                continue
            kind = ActionType.MOVE if hand in stance else ActionType.ADD
            out.extend(self._palm_contacts(state, hand, kind))
            if hand in stance:
                child = State(stance.without(hand), last_moved=hand)
                out.append(Transition(state, Action(hand, ActionType.BREAK), child))
        return out

    def _foot_steps(self, state: State, foot: str) -> list[Transition]:
        stance = state.stance
        standing = stance[FEET[1] if foot == LEFT_FOOT else FEET[0]]
        side = 1.0 if foot == LEFT_FOOT else -1.0
        yaw = standing.yaw
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy, dyaw = self._steps[:, 0], side * self._steps[:, 1], self._steps[:, 2]
        xs = standing.position[0] + c * dx - s * dy
        ys = standing.position[1] + s * dx + c * dy
        z_ref = standing.position[2]
        limit = self.config.step_height_max  # type: ignore[attr-defined]
        environment = self.context.environment
        found, heights = environment.index.project_down_batch(np.column_stack([xs, ys]), z_ref, limit)
        action = Action(foot, ActionType.MOVE)
        out = []
        corners = self._foot_corners[foot]
        seen: set[tuple[int, ...]] = set()
        for x, y, z, surface, heading in zip(xs, ys, heights, found, yaw + dyaw):
            if surface < 0:
                continue
            plane = environment.surfaces[surface]
            rotation = frame_from_normal_and_heading(plane.normal, float(heading))
            position = np.array([x, y, z])
            if self.config.snap_max > 0.0:  # type: ignore[attr-defined]
                position = snap_inside(plane, position, rotation, corners, self.config.snap_max)  # type: ignore[attr-defined]
            contact = Contact(foot, position, rotation, int(surface))
            if contact.identity in seen:
                continue
            seen.add(contact.identity)
            out.append(Transition(state, action, State(stance.replace(contact), last_moved=foot)))
        return out

    def _palm_contacts(self, state: State, hand: str, kind: ActionType) -> list[Transition]:
        stance = state.stance
        robot = self.context.robot
        torso = stance.torso_pose(robot.torso_height)
        shoulder = robot.shoulder_points(torso)[hand]
        c, s = math.cos(torso[5]), math.sin(torso[5])
        rotation_z = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        index = self.context.environment.index
        action = Action(hand, kind)
        out, seen = [], set()
        for direction in self._rays[hand] @ rotation_z.T:
            hit = index.raycast(shoulder, direction, self._ray_length)
            if hit is None:
                continue
            contact = Contact(hand, hit.point, frame_from_normal_up(hit.surface.normal), hit.surface.index)
            key = contact.key(1e-2)
            if key in seen:
                continue
            seen.add(key)
            out.append(Transition(state, action, State(stance.replace(contact), last_moved=hand)))
        return out


def snap_inside(surface, position: np.ndarray, rotation: np.ndarray, corners: np.ndarray,  # type: ignore[no-untyped-def]
                snap_max: float, iterations: int = 8) -> np.ndarray:
    """Slide a footprint inside its surface polygon, in the surface plane, by at most ``snap_max`` (m).

    Repeatedly moves the footprint back across the most violated polygon edge
    (the corners are ``corners`` in the contact frame). Returns the original
    position if no shift within ``snap_max`` makes it fit; the footprint check
    then rejects it.
    """
    a, b = surface.halfplanes
    local = surface.to_local(position + corners @ rotation.T)[:, :2]
    shift = np.zeros(2)
    for _ in range(iterations):
        slack = (local + shift) @ a.T - b
        worst = np.unravel_index(int(np.argmax(slack)), slack.shape)
        violation = float(slack[worst])
        if violation <= 0.0:
            break
        shift -= a[worst[1]] * (violation + 1e-4)
        if float(np.linalg.norm(shift)) > snap_max:
            return position
    else:
        if float(np.max((local + shift) @ a.T - b)) > 0.0:
            return position
    if not shift.any():
        return position
    return position + surface.rotation[:, :2] @ shift
