"""``clamber view``: the page renders in headless Chromium (WebGL by SwiftShader), with no script errors.

Needs the Debian packages ``chromium`` (``/usr/bin/chromium``); skipped without it:
``apt-get update && apt-get install -y --no-install-recommends chromium``.
"""
from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from clamber.app.cli import main
from clamber.formats.environment import environment_from_document
from clamber.model.robot import load_robot
from clamber_kinematics.commands import add_motion
from clamber_kinematics.motion import MotionSettings
from tests.unit.test_kinematics_plans import flat_plan, write_plan

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1200,800", "--enable-logging=stderr", "--v=0",
         # WebGL without a GPU: SwiftShader, which recent Chromium only uses when asked to
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]

needs_chromium = pytest.mark.skipif(not CHROMIUM.is_file(), reason="headless Chromium (/usr/bin/chromium) is not "
                                    "installed: apt-get install -y --no-install-recommends chromium")


def chromium(page: Path, tmp: Path, *mode: str) -> tuple[str, str]:
    """Run headless Chromium on ``page``; return (stdout, stderr log)."""
    profile = tmp / f"profile-{len(list(tmp.glob('profile-*')))}"
    proc = subprocess.run([str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}", *mode, page.as_uri()],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout, proc.stderr


def console_problems(log: str) -> list[str]:
    messages = [line for line in log.splitlines() if ":CONSOLE" in line]
    return [m for m in messages if re.search(r"error|uncaught|deprecated", m, re.IGNORECASE)]


@pytest.fixture(scope="module")
def plans(tmp_path_factory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("view")
    contacts_only = write_plan(folder / "contacts.json", flat_plan())
    document = flat_plan()
    env = environment_from_document(document["environment"]["document"])
    add_motion(document, env, load_robot(), MotionSettings(dt=0.1))
    assert document["stats"]["motion"]["status"] == "ok"
    moving = write_plan(folder / "motion.json", document)
    return folder, contacts_only, moving


def test_view_writes_one_self_contained_page(plans, capsys) -> None:  # type: ignore[no-untyped-def]
    folder, contacts_only, moving = plans
    assert main(["view", str(moving)]) == 0
    page = moving.with_suffix(".html")
    text = page.read_text()
    assert "robot animated" in capsys.readouterr().err
    assert "MeshCat" in text and "clamber-status" in text
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=|https?://[^\"' ]+\.js", text), "no external resources"
    out = folder / "contacts_page.html"
    assert main(["view", str(contacts_only), f"out={out}"]) == 0
    assert "contacts only" in out.read_text()
    assert main(["view", str(contacts_only), "meshes=plastic"]) == 2


@needs_chromium
def test_page_renders_in_headless_chromium(plans, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from PIL import Image

    _, contacts_only, moving = plans
    pictures = {}
    for name, plan in (("motion", moving), ("contacts", contacts_only)):
        page = tmp_path / f"{name}.html"
        assert main(["view", str(plan), f"out={page}"]) == 0
        shot = tmp_path / f"{name}.png"
        _, log = chromium(page, tmp_path, f"--screenshot={shot}")
        assert not console_problems(log), console_problems(log)
        pixels = np.asarray(Image.open(shot).convert("RGB")).astype(int)
        assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200 and pixels.std() > 20, f"{name}: blank canvas"
        pictures[name] = pixels
    # same camera, same contacts: what differs is the robot
    changed = np.any(np.abs(pictures["motion"] - pictures["contacts"]) > 30, axis=2)
    assert changed.mean() > 0.01, "the robot is not drawn"
    dom, log = chromium(tmp_path / "motion.html", tmp_path, "--dump-dom")
    status = re.search(r'id="clamber-status" data-commands="(\d+)" data-errors="(\d+)"', dom)
    assert status and int(status.group(1)) > 50 and status.group(2) == "0", dom[-500:]
    assert not console_problems(log), console_problems(log)
    assert json.loads(contacts_only.read_text()).get("trajectory") is None
