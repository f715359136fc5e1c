"""PNG pictures of plans and environments.

One PNG with two panels: a top view (XY, equal aspect) on the left and a 3-D
view on the right. Both show the surface polygons (ground light grey, walls
light blue), obstacle boxes, the start stance, the goal region and each contact
of the plan as its footprint rectangle, one colour per end effector
(left foot red, right foot purple, left hand blue, right hand orange), labelled
with the transition that placed it (start stance: 0). A plan's Ch. V
``guiding_path`` block (torso path by mode, segment boundaries, traversability
heat map) is drawn by :mod:`clamber.app.plot_guiding_path`.

Matplotlib is used through :class:`matplotlib.figure.Figure` and the Agg canvas
only (never ``pyplot``), so plotting needs no display, leaves the caller's global
backend alone and is safe to call from several threads.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from clamber.formats.guiding_path import GuidingPathBlock
from clamber.formats.plan_reader import plan_footprint_sizes, plan_stances
from clamber.model.geometry import rectangle_corners
from clamber.model.types import END_EFFECTORS, LEFT_FOOT, RIGHT_FOOT, Environment, Surface

__all__ = ["plot_plan", "plot_environment", "plan_figure", "EE_COLOURS"]

#: One colour per end effector (the dissertation's Fig. 4.4).
EE_COLOURS: dict[str, str] = {
    "left_foot": "#d62728",    # red
    "right_foot": "#8c3fb5",   # purple
    "left_hand": "#1f5fd0",    # blue
    "right_hand": "#ff8c00",   # orange
}
_OTHER_EE_COLOUR = "#555555"
_DEFAULT_SIZES: dict[str, tuple[float, float]] = {
    "left_foot": (0.22, 0.13), "right_foot": (0.22, 0.13),
    "left_hand": (0.10, 0.10), "right_hand": (0.10, 0.10),
}
_GROUND_FACE, _GROUND_EDGE = "#cfcfcf", "#8a8a8a"
_WALL_FACE, _WALL_EDGE = "#a9cbe8", "#4f86b8"
_OBSTACLE_FACE, _OBSTACLE_EDGE = "#4a4a4a", "#202020"
_GOAL_COLOUR = "#1a9641"
_PATH_COLOUR = "#303030"
_START_COLOUR = "#000000"
_FIGSIZE = (16.0, 8.0)
_DPI = 100
# Box faces as corner indices of _box_corners (bit i of the corner index: sign of axis i).
_BOX_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))


# --------------------------------------------------------------------------- public API

def plot_plan(document: Mapping[str, Any], environment: Environment, path: str | Path,
              title: str | None = None) -> Path:
    """Draw a plan file's dict (SPEC §2) over its environment; write a PNG to ``path``.

    Works for any status: a plan without stances (or with only the start stance)
    still shows the environment, the start stance and the goal, with the status in
    the title. Stances and footprint sizes are read by
    :mod:`clamber.formats.plan_reader` (a malformed one raises its
    :class:`~clamber.errors.InputError`). A ``guiding_path`` block (Ch. V,
    :mod:`clamber.formats.guiding_path`) is drawn too
    (:mod:`clamber.app.plot_guiding_path`). Returns the path written.
    """
    return _save(plan_figure(document, environment, title), path)


def plan_figure(document: Mapping[str, Any], environment: Environment, title: str | None = None) -> Any:
    """The :class:`matplotlib.figure.Figure` that :func:`plot_plan` writes (its axes: top view, 3-D view)."""
    from clamber.formats.guiding_path import read_guiding_path

    guide = read_guiding_path(document)
    stances = _plan_poses(document)
    if not stances:
        stances = [_stance_from_environment(environment)]
    sizes = plan_footprint_sizes(document, _DEFAULT_SIZES)
    placed = _new_contacts(stances)
    if title is None:
        title = _plan_title(document, environment, len(stances))
    return _figure(environment, title, stances, placed, sizes, guide)


def plot_environment(environment: Environment, path: str | Path, title: str | None = None) -> Path:
    """The same picture as :func:`plot_plan` without plan contacts: surfaces, obstacles, start, goal."""
    stances = [_stance_from_environment(environment)]
    sizes = dict(_DEFAULT_SIZES)
    placed = _new_contacts(stances)
    if title is None:
        title = (f"{environment.name} — {len(environment.surfaces)} surfaces, "
                 f"{len(environment.obstacles) + len(environment.mesh_obstacles)} obstacles")
    return _save(_figure(environment, title, stances, placed, sizes), path)


# --------------------------------------------------------------------------- plan reading

_Pose = tuple[np.ndarray, np.ndarray]  # position (3,), rotation matrix (3, 3)


def _plan_poses(document: Mapping[str, Any]) -> list[dict[str, _Pose]]:
    """The plan's stances as ``{end_effector: (position, rotation)}``, read by :func:`plan_stances`."""
    return [{ee: (c.position, c.rotation) for ee, c in stance.items()} for stance in plan_stances(document)]


def _stance_from_environment(environment: Environment) -> dict[str, _Pose]:
    return {c.end_effector: (np.asarray(c.position, dtype=float), np.asarray(c.rotation, dtype=float))
            for c in environment.start}


def _pose_key(pose: _Pose) -> tuple[int, ...]:
    position, rotation = pose
    values = np.concatenate([position, rotation[:, 0], rotation[:, 2]])
    return tuple(np.round(values / 1e-4).astype(np.int64).tolist())


def _new_contacts(stances: list[dict[str, _Pose]]) -> list[tuple[str, _Pose, list[int]]]:
    """Each distinct contact pose once, with the steps that placed it.

    A contact is new at step ``k`` when its end effector was absent from stance
    ``k - 1`` or held another pose there; every contact of stance 0 is new at 0.
    A pose re-used later (a foot stepping back) is drawn once, labelled with all
    its steps.
    """
    placed: dict[tuple[str, tuple[int, ...]], tuple[str, _Pose, list[int]]] = {}
    previous: dict[str, tuple[int, ...]] = {}
    for step, stance in enumerate(stances):
        current = {ee: _pose_key(pose) for ee, pose in stance.items()}
        for ee, pose in stance.items():
            key = current[ee]
            if previous.get(ee) == key:
                continue
            if (ee, key) in placed:
                placed[(ee, key)][2].append(step)
            else:
                placed[(ee, key)] = (ee, pose, [step])
        previous = current
    return list(placed.values())


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def _plan_title(document: Mapping[str, Any], environment: Environment, n_stances: int) -> str:
    env_doc = document.get("environment")
    name = env_doc.get("name") if isinstance(env_doc, Mapping) else None
    parts = [str(name or environment.name), str(document.get("status", "unknown"))]
    transitions = document.get("transitions")
    steps = len(transitions) if isinstance(transitions, list) else max(n_stances - 1, 0)
    parts.append(f"{steps} step{'s' if steps != 1 else ''}")
    solutions = document.get("solutions")
    if isinstance(solutions, list) and solutions and isinstance(solutions[-1], Mapping):
        cost = _number(solutions[-1].get("cost"))
        if cost is not None:
            parts.append(f"cost {cost:.3g}")
    stats = document.get("stats")
    if isinstance(stats, Mapping):
        seconds = _number(stats.get("planning_time_s"))
        if seconds is not None:
            parts.append(f"planned in {seconds:.2f} s" if seconds < 100 else f"planned in {seconds:.0f} s")
    title = " — ".join(parts)
    message = document.get("message")
    if document.get("status") != "success" and isinstance(message, str) and message.strip():
        text = " ".join(message.split())
        title += "\n" + (text if len(text) <= 140 else text[:137] + "...")
    return title


# --------------------------------------------------------------------------- geometry helpers

def _footprint(pose: _Pose, size: tuple[float, float]) -> np.ndarray:
    """World corners (4×3) of a footprint rectangle centred on the contact, in its x–y plane."""
    position, rotation = pose
    return position + rectangle_corners(size) @ rotation.T


def _box_corners(center: np.ndarray, size: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    signs = np.array([[(i >> a & 1) * 2 - 1 for a in range(3)] for i in range(8)], dtype=float)
    half = signs * 0.5 * np.asarray(size, dtype=float)
    return np.asarray(center, dtype=float) + half @ np.asarray(rotation).T


def _hull_2d(points: np.ndarray) -> np.ndarray:
    """Convex hull (CCW) of 2-D points (monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 9))))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _is_wall(surface: Surface) -> bool:
    if surface.kind == "wall":
        return True
    if surface.kind == "ground":
        return False
    return surface.tilt > math.radians(45.0)


def _colour(ee: str) -> str:
    return EE_COLOURS.get(ee, _OTHER_EE_COLOUR)


# --------------------------------------------------------------------------- drawing

def _figure(environment: Environment, title: str, stances: list[dict[str, _Pose]],
            placed: list[tuple[str, _Pose, list[int]]], sizes: Mapping[str, tuple[float, float]],
            guide: GuidingPathBlock | None = None) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the "3d" projection)

    fig = Figure(figsize=_FIGSIZE, dpi=_DPI)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.13, top=0.90 - 0.035 * title.count("\n"),
                        wspace=0.08)
    top = fig.add_subplot(1, 2, 1)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")

    surfaces = sorted(environment.surfaces, key=lambda s: float(np.max(s.vertices[:, 2])))
    obstacles = [_box_corners(b.center, b.size, b.rotation) for b in environment.obstacles]
    footprints = [(ee, pose, steps, _footprint(pose, sizes.get(ee, (0.1, 0.1))))
                  for ee, pose, steps in placed]
    midpoints = np.array([0.5 * (s[LEFT_FOOT][0] + s[RIGHT_FOOT][0]) for s in stances
                          if LEFT_FOOT in s and RIGHT_FOOT in s]).reshape(-1, 3)
    start = stances[0]
    goal_centre = np.asarray(environment.goal.position, dtype=float)
    goal_radius = float(environment.goal.radius)
    angles = np.linspace(0.0, 2.0 * math.pi, 73)
    ring = np.column_stack([goal_centre[0] + goal_radius * np.cos(angles),
                            goal_centre[1] + goal_radius * np.sin(angles),
                            np.full(angles.shape, goal_centre[2])])

    meshes = [m.triangles_corners() for m in environment.mesh_obstacles]
    extent = [np.array([m.lower, m.upper]) for m in environment.mesh_obstacles]   # the views fit the meshes too
    _draw_top(top, surfaces, obstacles, footprints, midpoints, start, goal_centre, goal_radius, extent)
    _draw_3d(ax3, surfaces, obstacles, footprints, midpoints, start, goal_centre, ring, extent)
    if meshes:
        _draw_meshes(top, ax3, meshes)
    handles = _legend_handles(surfaces, obstacles or meshes, footprints, len(midpoints) > 1)
    if guide is not None:
        from clamber.app.plot_guiding_path import draw_guiding_path, guiding_path_legend

        heat = draw_guiding_path(top, ax3, guide, environment)
        if heat is not None:
            bar = fig.colorbar(heat, ax=top, shrink=0.6, pad=0.01)
            bar.set_label("predicted traversability cost Δg_tr = exp(−|Γ+|) (heat map)", fontsize=9)
        handles += guiding_path_legend(guide)
    if environment.disturbances:
        _draw_disturbances(top, environment.disturbances)
        from matplotlib.patches import Patch

        handles.append(Patch(facecolor=_PUSH_COLOUR, edgecolor=_PUSH_COLOUR, alpha=0.25, linestyle=":",
                             label="disturbance region (arrow: mean push)"))

    fig.suptitle(title, fontsize=13)
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=10, frameon=False)
    return fig


_PUSH_COLOUR = "#e67e22"


def _draw_disturbances(top: Any, disturbances: Sequence[Any]) -> None:
    """Ch. VII disturbance regions (SPEC §1 ``disturbances``) in the top view: each region's XY box, dotted,
    with an arrow along its mean push (0.5 m per 100 kg m/s)."""
    from matplotlib.patches import Rectangle

    for d in disturbances:
        lo = np.asarray(d.center[:2]) - np.asarray(d.size[:2]) / 2
        top.add_patch(Rectangle(tuple(lo), float(d.size[0]), float(d.size[1]), facecolor=_PUSH_COLOUR, alpha=0.08,
                                edgecolor=_PUSH_COLOUR, linestyle=":", linewidth=1.0, zorder=1))
        push = np.mean(np.asarray(d.samples, dtype=float), axis=0)[:2] * 0.005
        if np.linalg.norm(push) > 1e-9:
            top.annotate("", xy=tuple(d.center[:2] + push), xytext=tuple(d.center[:2]), zorder=6,
                         arrowprops={"arrowstyle": "->", "color": _PUSH_COLOUR, "linewidth": 1.5})


def _draw_meshes(top: Any, ax3: Any, meshes: list[np.ndarray]) -> None:
    """Mesh obstacles (SPEC §1 extension, each t×3×3 triangle corners): their triangles projected
    top-down on the left, in 3-D on the right, in the obstacle colours."""
    from matplotlib.collections import PolyCollection
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    triangles = np.concatenate(meshes)
    top.add_collection(PolyCollection(list(triangles[:, :, :2]), facecolors=_OBSTACLE_FACE,
                                      edgecolors=_OBSTACLE_EDGE, linewidths=0.3, alpha=0.5, zorder=3))
    ax3.add_collection3d(Poly3DCollection(list(triangles), facecolors=_OBSTACLE_FACE, edgecolors=_OBSTACLE_EDGE,
                                          linewidths=0.2, alpha=0.6, zorder=3))


def _label_size(count: int, base: float) -> float:
    """Label font size: smaller when many contacts crowd the picture."""
    return base if count <= 60 else base - 1.0


def _label_text(steps: list[int]) -> str:
    text = ",".join(str(k) for k in steps[:4])
    return text + ("…" if len(steps) > 4 else "")


def _draw_top(ax: Any, surfaces: Sequence[Surface], obstacles: list[np.ndarray],
              footprints: list[tuple[str, _Pose, list[int], np.ndarray]], midpoints: np.ndarray,
              start: Mapping[str, _Pose], goal_centre: np.ndarray, goal_radius: float,
              extent: Sequence[np.ndarray] = ()) -> None:
    from matplotlib import patheffects
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.patches import Circle

    ground = [s.vertices[:, :2] for s in surfaces if not _is_wall(s)]
    walls = [s.vertices[:, :2] for s in surfaces if _is_wall(s)]
    if ground:
        ax.add_collection(PolyCollection(ground, facecolors=_GROUND_FACE, edgecolors=_GROUND_EDGE,
                                         linewidths=0.6, alpha=0.55, zorder=1))
    if walls:
        # Seen from above a wall is (nearly) a segment: a translucent face plus a bold edge.
        ax.add_collection(PolyCollection(walls, facecolors=_WALL_FACE, edgecolors=_WALL_EDGE,
                                         linewidths=1.8, alpha=0.6, zorder=2))
    if obstacles:
        ax.add_collection(PolyCollection([_hull_2d(c[:, :2]) for c in obstacles],
                                         facecolors=_OBSTACLE_FACE, edgecolors=_OBSTACLE_EDGE,
                                         linewidths=0.8, alpha=0.85, zorder=3))
    ax.add_patch(Circle(goal_centre[:2], goal_radius, facecolor=_GOAL_COLOUR, alpha=0.18,
                        edgecolor=_GOAL_COLOUR, linewidth=1.5, zorder=4))
    ax.plot([goal_centre[0]], [goal_centre[1]], marker="*", color=_GOAL_COLOUR, markersize=12, zorder=9)

    by_ee: dict[str, list[np.ndarray]] = {}
    upright: dict[str, list[np.ndarray]] = {}
    for ee, pose, _, corners in footprints:
        by_ee.setdefault(ee, []).append(corners[:, :2])
        if abs(float(pose[1][2, 2])) < 0.5:  # palm on a wall: its footprint is a segment from above
            upright.setdefault(ee, []).append(pose[0][:2])
    for ee, polygons in by_ee.items():
        colour = _colour(ee)
        ax.add_collection(PolyCollection(polygons, facecolors=colour, edgecolors=colour,
                                         linewidths=1.2, alpha=0.45, zorder=5))
        ax.add_collection(PolyCollection(polygons, facecolors="none", edgecolors=colour,
                                         linewidths=1.2, zorder=6))
    for ee, points in upright.items():
        xy = np.array(points)
        ax.plot(xy[:, 0], xy[:, 1], linestyle="none", marker="o", markersize=5,
                color=_colour(ee), zorder=6)

    # The start stance: black dashed outlines under the step-0 contacts.
    start_polys = [footprint[3][:, :2] for footprint in footprints if 0 in footprint[2]]
    if start_polys:
        ax.add_collection(PolyCollection(start_polys, facecolors="none", edgecolors=_START_COLOUR,
                                         linewidths=1.0, linestyles="--", zorder=7))
    if LEFT_FOOT in start and RIGHT_FOOT in start:
        mid = 0.5 * (start[LEFT_FOOT][0] + start[RIGHT_FOOT][0])
        ax.plot([mid[0]], [mid[1]], marker="s", color=_START_COLOUR, markersize=6, zorder=9)

    if len(midpoints) > 1:
        ax.add_collection(LineCollection([midpoints[:, :2]], colors=_PATH_COLOUR, linewidths=0.9,
                                         zorder=8))
        ax.plot(midpoints[:, 0], midpoints[:, 1], linestyle="none", marker=".", markersize=3,
                color=_PATH_COLOUR, zorder=8)

    outline = [patheffects.withStroke(linewidth=2.2, foreground="white")]
    for ee, pose, steps, _ in footprints:
        at = pose[0][:2]
        normal_xy = pose[1][:2, 2]
        if float(np.linalg.norm(normal_xy)) > 0.5:  # upright palm: label beside it, on the free side
            at = at + 0.09 * normal_xy / float(np.linalg.norm(normal_xy))
        ax.text(at[0], at[1], _label_text(steps), fontsize=_label_size(len(footprints), 7.0),
                ha="center", va="center", color=_colour(ee), fontweight="bold", zorder=10,
                path_effects=outline)

    points = [np.vstack(ground + walls)] if (ground or walls) else []
    points += [c[:, :2] for c in obstacles] + [f[3][:, :2] for f in footprints] + [e[:, :2] for e in extent]
    points.append(np.array([goal_centre[:2] - goal_radius, goal_centre[:2] + goal_radius]))
    xy = np.vstack(points)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.04 * float(max(hi - lo)) + 0.05
    # Fit the data (with a margin) and let the equal aspect widen whichever axis is short.
    ax.dataLim.update_from_data_xy(np.array([lo - pad, hi + pad]), ignore=True)
    ax.margins(0.0)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("top view", fontsize=11)
    ax.grid(True, linewidth=0.3, alpha=0.5)


def _draw_3d(ax: Any, surfaces: Sequence[Surface], obstacles: list[np.ndarray],
             footprints: list[tuple[str, _Pose, list[int], np.ndarray]], midpoints: np.ndarray,
             start: Mapping[str, _Pose], goal_centre: np.ndarray, ring: np.ndarray,
             extent: Sequence[np.ndarray] = ()) -> None:
    from matplotlib import patheffects
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    # Painter's order by hand: depth-sorting whole collections lets a large ground
    # polygon hide the small footprints lying on it.
    ax.computed_zorder = False
    ground = [s.vertices for s in surfaces if not _is_wall(s)]
    walls = [s.vertices for s in surfaces if _is_wall(s)]
    if ground:
        ax.add_collection3d(Poly3DCollection(ground, facecolors=_GROUND_FACE, edgecolors=_GROUND_EDGE,
                                             linewidths=0.5, alpha=0.45, zorder=1))
    if walls:
        ax.add_collection3d(Poly3DCollection(walls, facecolors=_WALL_FACE, edgecolors=_WALL_EDGE,
                                             linewidths=0.5, alpha=0.35, zorder=2))
    if obstacles:
        faces = [c[list(face)] for c in obstacles for face in _BOX_FACES]
        ax.add_collection3d(Poly3DCollection(faces, facecolors=_OBSTACLE_FACE, edgecolors=_OBSTACLE_EDGE,
                                             linewidths=0.4, alpha=0.7, zorder=3))
    ax.add_collection3d(Line3DCollection([ring], colors=_GOAL_COLOUR, linewidths=2.0, zorder=4))
    ax.plot([goal_centre[0]], [goal_centre[1]], [goal_centre[2]], marker="*", color=_GOAL_COLOUR,
            markersize=10, linestyle="none", zorder=9)

    by_ee: dict[str, list[np.ndarray]] = {}
    for ee, pose, _, corners in footprints:
        # Lift a hair along the contact normal so the footprint is not coplanar with its surface.
        by_ee.setdefault(ee, []).append(corners + 0.004 * pose[1][:, 2])
    for ee, polygons in by_ee.items():
        colour = _colour(ee)
        ax.add_collection3d(Poly3DCollection(polygons, facecolors=colour, edgecolors=colour,
                                             linewidths=0.8, alpha=0.75, zorder=5))
    if LEFT_FOOT in start and RIGHT_FOOT in start:
        mid = 0.5 * (start[LEFT_FOOT][0] + start[RIGHT_FOOT][0])
        ax.plot([mid[0]], [mid[1]], [mid[2]], marker="s", color=_START_COLOUR, markersize=5,
                linestyle="none", zorder=9)
    if len(midpoints) > 1:
        ax.add_collection3d(Line3DCollection([midpoints + [0.0, 0.0, 0.01]], colors=_PATH_COLOUR,
                                             linewidths=0.9, zorder=8))
    outline = [patheffects.withStroke(linewidth=2.2, foreground="white")]
    for ee, pose, steps, _ in footprints:
        label_at = pose[0] + 0.08 * pose[1][:, 2]
        ax.text(label_at[0], label_at[1], label_at[2], _label_text(steps),
                fontsize=_label_size(len(footprints), 8.0), ha="center",
                va="center", color=_colour(ee), fontweight="bold", zorder=10, path_effects=outline)

    points = ([np.vstack(ground + walls)] if (ground or walls) else []) + obstacles
    points += [f[3] for f in footprints] + [ring] + list(extent)
    xyz = np.vstack(points)
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    span = np.maximum(hi - lo, 1e-3)
    largest = float(span.max())
    # Equal-ish aspect: true proportions, but no axis thinner than 15 % of the largest.
    shown = np.maximum(span, 0.15 * largest)
    centre = 0.5 * (lo + hi)
    low = centre - 0.5 * shown
    low[2] = min(low[2], lo[2])  # keep flat scenes on the floor of the box
    high = low + shown
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect(tuple(shown.tolist()), zoom=0.95)
    ax.view_init(elev=28.0, azim=-60.0)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("3-D view", fontsize=11)
    ax.tick_params(labelsize=8)


def _legend_handles(surfaces: Sequence[Surface], obstacles: list[np.ndarray],
                    footprints: list[tuple[str, _Pose, list[int], np.ndarray]],
                    has_path: bool) -> list[Any]:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    present = {f[0] for f in footprints}
    order = [ee for ee in END_EFFECTORS if ee in present] + sorted(present - set(END_EFFECTORS))
    handles: list[Any] = [Patch(facecolor=_colour(ee), edgecolor=_colour(ee), alpha=0.75,
                                label=ee.replace("_", " ")) for ee in order]
    if any(not _is_wall(s) for s in surfaces):
        handles.append(Patch(facecolor=_GROUND_FACE, edgecolor=_GROUND_EDGE, label="ground surface"))
    if any(_is_wall(s) for s in surfaces):
        handles.append(Patch(facecolor=_WALL_FACE, edgecolor=_WALL_EDGE, label="wall surface"))
    if obstacles:
        handles.append(Patch(facecolor=_OBSTACLE_FACE, edgecolor=_OBSTACLE_EDGE, label="obstacle"))
    handles.append(Patch(facecolor="none", edgecolor=_START_COLOUR, linestyle="--",
                         label="start stance (0)"))
    handles.append(Line2D([], [], color=_GOAL_COLOUR, marker="*", linewidth=1.5, label="goal region"))
    if has_path:
        handles.append(Line2D([], [], color=_PATH_COLOUR, linewidth=0.9, marker=".",
                              label="feet mid-point path"))
    return handles


def _save(fig: Any, path: str | Path) -> Path:
    """Write the figure as PNG atomically (:func:`clamber.formats.plan.write_atomic`)."""
    from clamber.formats.plan import write_atomic

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(path, lambda handle: fig.savefig(handle, format="png", dpi=_DPI), binary=True)
