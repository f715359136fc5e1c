"""clamber.app.plot: PNG pictures of plans and environments."""
from __future__ import annotations

import copy
import json
import math
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from clamber.formats.environment import environment_from_document
from clamber.app.plot import EE_COLOURS, plot_environment, plot_plan

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples" / "formats"
PALM_ON_WALL = EXAMPLES / "palm_on_wall.plan.json"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _rgb(hex_colour: str) -> np.ndarray:
    return np.array([int(hex_colour[i:i + 2], 16) / 255.0 for i in (1, 3, 5)])


def _read_png(path: Path) -> np.ndarray:
    from matplotlib.image import imread

    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = imread(str(path))
    assert image.ndim == 3 and image.shape[2] in (3, 4)
    return image[..., :3]


def _has_colour(image: np.ndarray, hex_colour: str, tolerance: float = 0.12, min_pixels: int = 10) -> bool:
    distance = np.abs(image - _rgb(hex_colour).astype(image.dtype)).max(axis=-1)
    return int((distance < tolerance).sum()) >= min_pixels


def _assert_not_blank(image: np.ndarray) -> None:
    assert float(image.var()) > 1e-3
    levels = np.round(image.reshape(-1, 3) * 31).astype(np.int64)
    distinct = np.unique(levels[:, 0] * 1024 + levels[:, 1] * 32 + levels[:, 2])
    assert len(distinct) > 20


@pytest.fixture(scope="module")
def palm_plan() -> dict:
    return json.loads(PALM_ON_WALL.read_text())


@pytest.fixture(scope="module")
def palm_env(palm_plan):
    return environment_from_document(palm_plan["environment"]["document"])


def test_plot_plan_writes_png_with_contact_colours(tmp_path, palm_plan, palm_env):
    out = plot_plan(palm_plan, palm_env, tmp_path / "plan.png")
    assert out == tmp_path / "plan.png" and out.is_file()
    image = _read_png(out)
    assert 700 <= image.shape[0] <= 1000 and 1400 <= image.shape[1] <= 2000
    _assert_not_blank(image)
    for ee in ("left_foot", "right_foot", "left_hand"):
        assert _has_colour(image, EE_COLOURS[ee]), ee
    # No temporary file is left next to the picture.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.png"]


def test_plot_plan_accepts_str_path_and_title(tmp_path, palm_plan, palm_env):
    out = plot_plan(palm_plan, palm_env, str(tmp_path / "sub" / "titled.png"), title="my title")
    assert isinstance(out, Path) and out.is_file()
    _assert_not_blank(_read_png(out))


def test_plot_plan_overwrites_existing_file(tmp_path, palm_plan, palm_env):
    target = tmp_path / "plan.png"
    target.write_bytes(b"old")
    plot_plan(palm_plan, palm_env, target)
    assert target.read_bytes()[:8] == PNG_SIGNATURE


def test_plot_environment(tmp_path, palm_env):
    out = plot_environment(palm_env, tmp_path / "env.png")
    image = _read_png(out)
    _assert_not_blank(image)
    # The start stance's feet are drawn; no palm is in the environment's start.
    assert _has_colour(image, EE_COLOURS["left_foot"])
    assert not _has_colour(image, EE_COLOURS["left_hand"], tolerance=0.05, min_pixels=30)


@pytest.mark.parametrize("keep_stances", [1, 0])
def test_no_plan_with_only_start_renders(tmp_path, palm_plan, palm_env, keep_stances):
    document = copy.deepcopy(palm_plan)
    document.update(status="no_plan", message="search space exhausted", transitions=[], solutions=[])
    document["stances"] = document["stances"][:keep_stances]
    out = plot_plan(document, palm_env, tmp_path / "no_plan.png")
    image = _read_png(out)
    _assert_not_blank(image)
    assert _has_colour(image, EE_COLOURS["right_foot"])


def test_malformed_stance_is_an_input_error_naming_the_field(tmp_path, palm_plan, palm_env):
    """Stances are read by the one plan reader: a bad quaternion is bad input, not a silently skipped contact."""
    from clamber.errors import InputError

    document = copy.deepcopy(palm_plan)
    document["stances"][2]["contacts"]["right_foot"]["quaternion"] = [0, 0, 0, 2]
    with pytest.raises(InputError, match=r"stances\[2\]\.contacts\.right_foot\.quaternion is not unit length"):
        plot_plan(document, palm_env, tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()


def test_minimal_document_renders(tmp_path, palm_env):
    """A plan dict missing optional blocks (robot, stats, solutions) still renders."""
    out = plot_plan({"status": "error", "message": "x" * 500}, palm_env, tmp_path / "error.png")
    _assert_not_blank(_read_png(out))


def test_plot_does_not_touch_pyplot(tmp_path, palm_plan, palm_env):
    """Plotting never imports pyplot (no global backend switch, no display needed)."""
    already = "matplotlib.pyplot" in sys.modules
    plot_plan(palm_plan, palm_env, tmp_path / "a.png")
    if not already:
        assert "matplotlib.pyplot" not in sys.modules


def test_concurrent_plots(tmp_path, palm_plan, palm_env):
    errors: list[BaseException] = []

    def work(i: int) -> None:
        try:
            plot_plan(palm_plan, palm_env, tmp_path / f"t{i}.png")
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for i in range(3):
        _assert_not_blank(_read_png(tmp_path / f"t{i}.png"))


# --------------------------------------------------------------------------- a large scene

def _quat_z(yaw: float) -> list[float]:
    return [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]


def _large_scene() -> tuple[dict, dict]:
    """~60 surfaces (stones, tilted plates, walls), obstacles, and a ~100-stance plan with palms."""
    surfaces = [{"kind": "ground", "vertices": [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]}]
    for i in range(12):
        for j in range(3):
            x0, y0, z = 1.2 + 0.8 * i, -1.0 + 0.7 * j, 0.05 * ((i + j) % 4)
            surfaces.append({"kind": "ground", "vertices": [[x0, y0, z], [x0 + 0.7, y0, z],
                                                            [x0 + 0.7, y0 + 0.6, z], [x0, y0 + 0.6, z]]})
    for i in range(12):  # plates tilted 15 degrees about x
        x0, t = 1.2 + 0.8 * i, math.radians(15)
        surfaces.append({"kind": "any", "vertices": [[x0, 1.2, 0.0], [x0 + 0.7, 1.2, 0.0],
                                                     [x0 + 0.7, 1.2 + 0.5 * math.cos(t), 0.5 * math.sin(t)],
                                                     [x0, 1.2 + 0.5 * math.cos(t), 0.5 * math.sin(t)]]})
    for i in range(10):  # walls at y = 2 facing -y
        x0 = 1.0 * i
        surfaces.append({"kind": "wall", "vertices": [[x0, 2.0, 0], [x0 + 0.9, 2.0, 0],
                                                      [x0 + 0.9, 2.0, 2], [x0, 2.0, 2]]})
    assert 55 <= len(surfaces) <= 65
    env_doc = {
        "format": "clamber.environment/1", "name": "large_scene", "friction": 0.6,
        "surfaces": surfaces,
        "start": {"left_foot": {"position": [0, 0.1, 0], "quaternion": [0, 0, 0, 1]},
                  "right_foot": {"position": [0, -0.1, 0], "quaternion": [0, 0, 0, 1]}},
        "goal": {"position": [0.0, 0.0, 0.0], "radius": 0.3},
        "obstacles": [{"center": [2.0 + 2.5 * k, 0.0, 1.6], "size": [0.3, 0.3, 0.4],
                       "quaternion": _quat_z(0.3 * k)} for k in range(4)],
    }
    wall_q = [math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)]  # contact z axis = -y
    stances = []
    left = {"position": [0, 0.1, 0], "quaternion": [0, 0, 0, 1], "surface": 0}
    right = {"position": [0, -0.1, 0], "quaternion": [0, 0, 0, 1], "surface": 0}
    contacts = {"left_foot": left, "right_foot": right}
    stances.append({"contacts": copy.deepcopy(contacts)})
    transitions = []
    for k in range(1, 100):
        x = 0.1 * k
        if k % 10 == 5:
            ee, kind = "left_hand", ("add" if "left_hand" not in contacts else "move")
            contacts[ee] = {"position": [x, 2.0, 1.1], "quaternion": wall_q, "surface": 50}
        elif k % 10 == 9 and "left_hand" in contacts:
            ee, kind = "left_hand", "break"
            del contacts[ee]
        else:
            ee, kind = ("left_foot" if k % 2 else "right_foot"), "move"
            y = 0.1 if ee == "left_foot" else -0.1
            contacts[ee] = {"position": [x, y, 0.05 * (k % 4)], "quaternion": _quat_z(0.02 * k), "surface": 1}
        stances.append({"contacts": copy.deepcopy(contacts)})
        transitions.append({"end_effector": ee, "type": kind, "cost": {"total": 1.0}})
    plan = {"format": "clamber.plan/1", "status": "success", "message": "",
            "robot": {"name": "talos", "end_effectors": {
                "left_foot": {"shape": "rectangle", "size": [0.22, 0.13]},
                "right_foot": {"shape": "rectangle", "size": [0.22, 0.13]},
                "left_hand": {"shape": "rectangle", "size": [0.1, 0.1]},
                "right_hand": {"shape": "rectangle", "size": [0.1, 0.1]}}},
            "environment": {"name": "large_scene", "document": env_doc},
            "stances": stances, "transitions": transitions,
            "solutions": [{"time_s": 3.0, "cost": 120.5}, {"time_s": 9.0, "cost": 99.0}],
            "stats": {"planning_time_s": 12.3}}
    return env_doc, plan


def test_large_scene_renders(tmp_path):
    env_doc, plan = _large_scene()
    env = environment_from_document(env_doc)
    out = plot_plan(plan, env, tmp_path / "large.png")
    image = _read_png(out)
    _assert_not_blank(image)
    assert _has_colour(image, EE_COLOURS["left_hand"])
    assert _has_colour(image, "#4a4a4a", tolerance=0.08)  # obstacles
