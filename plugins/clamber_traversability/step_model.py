"""The torso window and the footstep translation tuples A(v) of Ch. V (Fig. 5.3, Eq. 5.5, §5.5).

A torso pose ``p_t = (x, y, θ)`` stands for every pair of feet whose mid-point
is ``(x, y)`` and whose mean yaw is ``θ`` (Eq. 3.1). Its *foot combinations*
Γ are the pairs the step model can produce, centred on the torso (Eq. 5.5):
for a step that puts the right foot at ``(x, y, θ)`` in the left foot's frame,
``θ_lf = −θ/2``, ``θ_rf = +θ/2`` and the feet lie at ``∓½ R(θ_lf) (x, y)``.

One step from a combination moves one foot; the new feet mid-point is a
torso translation. A *footstep translation tuple* α = (t_lf, t_rf, t_ex) is
the two start feet and the moved foot in the torso frame; A(v) is the set of
tuples whose translation lies in the torso-grid cell of ``v`` (the cell of
half-width ``resolution / 2`` about ``v``, as the released code bins them).

The torso moves of the guiding path are the grid cells inside the *torso
window*, the inner quarter of the foot-transition ellipse (foot radii
0.7 × 0.3 m; window semi-axes 0.35 × 0.15 m, Fig. 5.3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Foot-transition ellipse radii (m) along and across the heading (Fig. 5.3).
FOOT_RADII: tuple[float, float] = (0.7, 0.3)
#: The torso window: the ellipse's inner quarter (semi-axes half the foot radii).
WINDOW_SCALE = 0.5


def core_step_model() -> np.ndarray:
    """``(k, 3)`` steps ``(x, y, θ)`` (m, m, rad) of the core's Fig. 3.1 transition model (its defaults).

    ``y`` is towards the moving foot's side; the same set is used for both feet.
    """
    from clamber.builtin.transition import ContactProjectionConfig

    config = ContactProjectionConfig()
    return np.array([(x, y, math.radians(t)) for x in config.step_x for y in config.step_y
                     for t in config.step_yaw_deg], dtype=float)


def window_moves(resolution: float, heading: float = 0.0, radii: tuple[float, float] = FOOT_RADII) -> np.ndarray:
    """``(D, 2)`` integer grid offsets inside the torso window of a torso at ``heading`` (rad), origin excluded.

    A cell offset ``(i, j)`` is kept when ``(i r, j r)`` turned into the torso
    frame lies in the ellipse ``(x / a)² + (y / b)² ≤ 1/4``, ``a, b = radii``.
    """
    reach = int(math.ceil(radii[0] * WINDOW_SCALE / resolution))
    i, j = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1), indexing="ij")
    offsets = np.column_stack([i.ravel(), j.ravel()])
    c, s = math.cos(heading), math.sin(heading)
    world = offsets * resolution
    local = np.column_stack([c * world[:, 0] + s * world[:, 1], -s * world[:, 0] + c * world[:, 1]])
    inside = (local[:, 0] / radii[0]) ** 2 + (local[:, 1] / radii[1]) ** 2 <= WINDOW_SCALE ** 2 + 1e-9
    keep = inside & np.any(offsets != 0, axis=1)
    return offsets[keep]


def foot_combinations(steps: np.ndarray) -> np.ndarray:
    """Γ of Eq. 5.5 about a torso at the origin, heading 0: ``(G, 2, 3)`` left and right foot ``(x, y, yaw)``.

    Each step of either foot gives one pair; pairs equal to 1 mm / 1 mrad are kept once.
    """
    pairs = []
    for x, y, yaw in steps:
        for moving_left in (False, True):
            side = 1.0 if moving_left else -1.0
            standing_yaw = -yaw / 2.0
            c, s = math.cos(standing_yaw), math.sin(standing_yaw)
            half = 0.5 * np.array([c * x - s * side * y, s * x + c * side * y])
            moved = (half[0], half[1], yaw / 2.0)
            standing = (-half[0], -half[1], standing_yaw)
            pairs.append((moved, standing) if moving_left else (standing, moved))
    combos = np.array(pairs, dtype=float)
    _, first = np.unique(np.round(combos.reshape(len(combos), -1), 3), axis=0, return_index=True)
    return combos[np.sort(first)]


@dataclass(frozen=True)
class TranslationTuples:
    """A(v) for every torso direction, as flat arrays (§5.5).

    Attributes
    ----------
    directions
        ``(D, 2)`` torso translations ``v`` (m) in the torso frame: the window's grid cells.
    combination
        ``(K,)`` index into :attr:`combinations` of each tuple's start feet.
    moved
        ``(K, 2)`` the moved foot's position (m) in the torso frame (t_ex).
    direction
        ``(K,)`` index into :attr:`directions` of each tuple's cell.
    combinations
        ``(G, 2, 3)`` the start foot pairs (t_lf, t_rf with yaws).
    """

    directions: np.ndarray
    combination: np.ndarray
    moved: np.ndarray
    direction: np.ndarray
    combinations: np.ndarray

    def feet(self) -> np.ndarray:
        """``(K, 3, 2)`` the three foot positions of each tuple: left, right, moved (torso frame, m)."""
        start = self.combinations[self.combination][:, :, :2]
        return np.concatenate([start, self.moved[:, None, :]], axis=1)


def translation_tuples(steps: np.ndarray, resolution: float,
                       radii: tuple[float, float] = FOOT_RADII) -> TranslationTuples:
    """A(v) of §5.5 for the window cells of a torso at heading 0 on a grid of ``resolution`` (m)."""
    combos = foot_combinations(steps)
    moves = window_moves(resolution, 0.0, radii)
    lookup = {tuple(m): k for k, m in enumerate(moves.tolist())}
    combination, moved, direction = [], [], []
    for g, (left, right) in enumerate(combos):
        for moving_left in (False, True):
            standing = right if moving_left else left
            side = 1.0 if moving_left else -1.0
            c, s = math.cos(standing[2]), math.sin(standing[2])
            dx, dy = steps[:, 0], side * steps[:, 1]
            feet = np.column_stack([standing[0] + c * dx - s * dy, standing[1] + s * dx + c * dy])
            middle = 0.5 * (feet + standing[:2])
            cells = np.floor(middle / resolution + 0.5).astype(int)
            for k, cell in enumerate(cells.tolist()):
                d = lookup.get(tuple(cell))
                if d is not None:
                    combination.append(g)
                    moved.append(feet[k])
                    direction.append(d)
    return TranslationTuples(moves * resolution, np.array(combination, dtype=np.intp),
                             np.array(moved, dtype=float).reshape(-1, 2), np.array(direction, dtype=np.intp),
                             combos)
