"""Built-in scenes: seeded generators of the dissertation's test environments.

Each generator takes a seed and returns a SPEC §1 environment document made
of plain JSON data; the same seed always gives the same document (randomness
comes only from ``numpy.random.default_rng(seed)``). Scenes whose
``SceneInfo.seeded`` is false ignore the seed.

Conventions shared by every scene: the robot starts with both feet flat on a
flat start patch, facing +X (quaternion ``[0, 0, 0, 1]``), at
``(x0, y0 ± 0.1, z0)``, which is ``(0, ±0.1, 0)`` everywhere except
``two_corridor``/``two_staircase`` (a random point of the lower room); the goal
(radius 0.2 m, Ch. V's r_g) lies on a flat walking surface. Walking surfaces
have ``kind: ground``, palm surfaces ``kind: wall``; rubble tiles and wall
patches may intersect or cover one another (the planner projects onto the
highest surface). Disturbance momenta use Talos' mass, 93 kg.

>>> from clamber.scenes import load_scene
>>> load_scene("rubble_field", seed=3).name
'rubble_field'
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from clamber.errors import InputError
from clamber.scenes.basic import flat, narrow_flat, slope_25, stairs, steep_slope, walk_flat_with_wall, wide_gap
from clamber.scenes.corridors import two_corridor, two_staircase
from clamber.scenes.platform import oil_platform, oil_platform_y_wind
from clamber.scenes.rubble import random_surfaces, rubble_corridor, rubble_field, rubble_with_wall
from clamber.model.types import Environment


@dataclass(frozen=True)
class SceneInfo:
    """What a built-in scene reproduces.

    Attributes
    ----------
    name
        The scene's name (``builtin:<name>``).
    description
        One or two sentences: what the scene is and what it reproduces.
    chapter
        Where the dissertation describes it, e.g. ``"Ch. VI §6.7.1"``.
    seeded
        Whether the document depends on the seed (random scenes).
    """

    name: str
    description: str
    chapter: str
    seeded: bool = True


Generator = Callable[[int], dict[str, Any]]

_TABLE: list[tuple[str, str, str, bool, Generator]] = [
    ("flat", "Flat ground, goal 3 m ahead: the smoke test (first valid plan on flat 3 m).",
     "smoke test", False, flat),
    ("stairs", "Plain stairs up: five 0.3 m deep steps, then a 1.5 m landing with the goal, each 0.13 m higher.",
     "smoke test", False, stairs),
    ("walk_flat_with_wall", "The SPEC §4 example: flat ground with one wall at y = 0.6 m, goal 1.2 m ahead.",
     "SPEC §4", False, walk_flat_with_wall),
    ("random_surfaces", "Random surface environment: randomly tilted (±20°) overlapping quadrilaterals, "
     "2–4 m long, between flat start and goal patches, with tilted wall quads beside the path for palms.",
     "Ch. IV §4.6.1", True, random_surfaces),
    ("two_corridor", "Two-corridor environment: two 4.5 m x 6 m rooms joined by two parallel 4.5 m corridors, "
     "built of 1.5 m patches each flat or rubble (0.5 m quads, ±20°) with probability 1/2, walls made the "
     "same way; random start in the lower room, random goal in the upper room.",
     "Ch. V §5.11.1", True, two_corridor),
    ("two_staircase", "Two-staircase environment: as two_corridor, but the upper room is raised a random "
     "1.0–1.5 m over 9 stairs per corridor, each stair flat or rubble with probability 1/2.",
     "Ch. V §5.11.2", True, two_staircase),
    ("wide_gap", "Wide gap: flat ground with a 0.5 m wide gap across the path, goal beyond it.",
     "Ch. VI §6.7.1", False, wide_gap),
    ("steep_slope", "Steep slope: a flat start platform, a 3 m long 30° slope going down, a flat landing "
     "with the goal (friction 0.5: steeper than the friction cone, no planner can descend it).",
     "Ch. VI §6.7.2", False, steep_slope),
    ("slope_25", "Walkable steep slope: as steep_slope at 25°, just inside the μ = 0.5 friction cone "
     "(26.6°).", "Ch. VI §6.7.2 (variant)", False, slope_25),
    ("rubble_field", "Rubble field: 14 convex surfaces tilted in X and Y uniformly in ±20° between flat "
     "start and goal patches, goal 3.4 m away.", "Ch. VI §6.7.3", True, rubble_field),
    ("rubble_corridor", "Rubble corridor: a ±20° rubble path between two walls of slightly leaning panels "
     "at about ±0.65 m that palms can use, goal 3.8 m away.", "Ch. VI §6.7.4", True, rubble_corridor),
    ("narrow_flat", "Narrow flat ground: a 0.7 m wide, 2.2 m long strip with lateral pushes m·[0, ±0.6, 0] "
     "kg m/s, 1 % per 0.1 s.", "Ch. VII §7.8.2", False, narrow_flat),
    ("rubble_with_wall", "Rubble with wall: a 2.0 x 1.8 m corridor of 4 x 4 stepping stones (0.35 x 0.3 m, "
     "±20°, z ±0.05 m) with one side wall at y = 1.1 m, out of reach of the straight path; pushes "
     "m·[0, 0.5–0.8, 0] towards the wall.", "Ch. VII §7.8.3", True, rubble_with_wall),
    ("oil_platform", "Oil platform: a deck with bulkheads, non-contactable structures (electronics "
     "cabinet, pipes), a -X wind m·[-0.6–-0.8, 0, 0] except in the shelter behind the central cabinet.",
     "Ch. VII §7.8.4", False, oil_platform),
    ("oil_platform_y_wind", "Oil platform in a +Y wind m·[0, 0.6–0.8, 0] except in the shelter on the "
     "cabinet's +Y side.", "Ch. VII §7.8.4", False, oil_platform_y_wind),
]

#: name -> (info, generator(seed) -> SPEC §1 document)
SCENES: dict[str, tuple[SceneInfo, Generator]] = {
    name: (SceneInfo(name, description, chapter, seeded), generator)
    for name, description, chapter, seeded, generator in _TABLE
}


def scene_document(name: str, seed: int = 0) -> dict[str, Any]:
    """The SPEC §1 document of built-in scene ``name`` for ``seed``.

    Raises
    ------
    InputError
        For an unknown name; the message lists the available ones.
    """
    if name not in SCENES:
        raise InputError(f"unknown environment {name!r}; available: {sorted(SCENES)}")
    return SCENES[name][1](int(seed))


def load_scene(name: str, seed: int = 0) -> Environment:
    """Generate and validate built-in scene ``name`` (source ``builtin:<name>?seed=<seed>``)."""
    from clamber.formats.environment import environment_from_document

    return environment_from_document(scene_document(name, seed), source=f"builtin:{name}?seed={seed}")


def list_scenes() -> list[SceneInfo]:
    """Every built-in scene, in a fixed order (simple scenes first, then by chapter)."""
    return [info for info, _ in SCENES.values()]


__all__ = ["SCENES", "SceneInfo", "list_scenes", "load_scene", "scene_document"]
