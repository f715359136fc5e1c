"""Issue 14 end to end: a depth-camera cloud of a builtin scene → ``clamber surfaces`` → plan → validated
against the ORIGINAL scene by geometry (``clamber validate plan env=ORIGINAL contacts=geometry``)."""
from __future__ import annotations

import copy
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from clamber.app.cli import compose, main, run_plan
from clamber.formats.environment import load_environment
from clamber.scenes import load_scene
from clamber.surfaces.camera import default_viewpoint, depth_camera
from clamber.validate import validate_plan


@pytest.fixture(scope="module")
def camera_plan(tmp_path_factory) -> tuple[Path, Path, dict]:
    """stairs seen by a depth camera (150 000 points, 5 mm noise, one viewpoint), extracted and planned on."""
    folder = tmp_path_factory.mktemp("camera")
    scene = load_scene("stairs")
    original = folder / "stairs.yaml"
    original.write_text(yaml.safe_dump(scene.document))
    start = folder / "start.yaml"
    start.write_text(yaml.safe_dump({"start": scene.document["start"], "goal": scene.document["goal"]}))
    cloud = folder / "stairs_camera.npy"
    np.save(cloud, depth_camera(scene, 150_000, default_viewpoint(scene), 0.005))
    extracted = folder / "extracted.yaml"
    assert main(["surfaces", str(cloud), f"out={extracted}", f"start={start}"]) == 0
    out = folder / "plan.json"
    cfg, registry = compose([f"env={extracted}", f"out={out}", "plot=null", "time_limit=20",
                             "search.stop_at_first=true", "progress=false"])
    code, _ = run_plan(cfg, registry)
    assert code == 0
    return original, out, json.loads(out.read_text())


def test_the_plan_on_the_extracted_cloud_validates_against_the_original_scene(camera_plan, capsys):
    original, path, plan = camera_plan
    assert plan["status"] == "success" and len(plan["stances"]) >= 8
    assert validate_plan(plan).ok                                   # on the extracted environment it embeds
    report = validate_plan(plan, load_environment(original), contacts="geometry")
    assert report.ok, report.summary()
    contacts = sum(len(s["contacts"]) for s in plan["stances"])
    assert report.checked["surface"] == 2 * contacts               # re-identified, then checked
    for check in ("contact", "footprint", "normal", "balance", "collision", "start", "goal"):
        assert report.checked.get(check, 0) > 0, check
    capsys.readouterr()
    assert main(["validate", str(path), f"env={original}", "contacts=geometry"]) == 0
    assert "valid" in capsys.readouterr().out


def test_by_index_the_extracted_plan_does_not_match_the_original(camera_plan):
    """Without contacts=geometry the indices and the hash are the extracted file's: rejected, as before."""
    original, _, plan = camera_plan
    report = validate_plan(plan, load_environment(original))
    assert "environment" in report.failed_checks


def test_a_foot_shifted_onto_thin_air_is_rejected_naming_the_stance(camera_plan):
    original, _, plan = camera_plan
    shifted = copy.deepcopy(plan)
    last = len(shifted["stances"]) - 1
    moved = shifted["transitions"][last - 1]["end_effector"]
    shifted["stances"][last]["contacts"][moved]["position"][1] += 2.0   # 2 m beside the 1 m wide stairs
    report = validate_plan(shifted, load_environment(original), contacts="geometry")
    surface = [v for v in report.violations if v.check == "surface"]
    assert [(v.stance, v.end_effector) for v in surface] == [(last, moved)]
    assert "lies on no surface of" in surface[0].message and "nearest is surface" in surface[0].message
    assert str(surface[0]).startswith(f"stance {last}, {moved}: ")
    assert not {"contact", "footprint", "normal"} & report.failed_checks   # its other checks were skipped


def test_a_contact_off_the_original_plane_by_more_than_5_mm_is_named_by_the_contact_check(camera_plan):
    """Re-identification only picks the surface (within 2 cm); the 5 mm rule still judges the contact."""
    original, _, plan = camera_plan
    raised = copy.deepcopy(plan)
    last = len(raised["stances"]) - 1
    moved = raised["transitions"][last - 1]["end_effector"]
    quaternion = raised["stances"][last]["contacts"][moved]["quaternion"]
    normal = Rotation.from_quat(quaternion).as_matrix()[:, 2]
    position = np.asarray(raised["stances"][last]["contacts"][moved]["position"]) + 0.012 * normal
    raised["stances"][last]["contacts"][moved]["position"] = position.tolist()
    report = validate_plan(raised, load_environment(original), contacts="geometry")
    (violation,) = [v for v in report.violations if v.check == "contact"]
    assert (violation.stance, violation.end_effector) == (last, moved)
    found = re.match(r"contact (\d\.\d{3}) m above surface \d+ \(tolerance 0\.005 m\)", violation.message)
    assert found and math.isclose(float(found.group(1)), 0.012, abs_tol=0.003), violation.message


def test_an_unknown_contacts_mode_is_bad_input(camera_plan, capsys):
    _, path, _ = camera_plan
    assert main(["validate", str(path), "contacts=nearest"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("clamber: error: ") and "contacts" in line and "nearest" in line


def test_each_start_foot_of_the_extracted_environment_lies_inside_one_surface(camera_plan):
    """The given start's feet are kept on one convex piece (the start pad), so the plan's first stance
    passes the footprint rule on the extracted environment as well as on the original."""
    from clamber.formats.plan_reader import plan_environment
    from clamber.model.geometry import rectangle_corners

    _, _, plan = camera_plan
    extracted = plan_environment(plan)
    for contact in extracted.start:
        corners = contact.position + rectangle_corners((0.2, 0.12)) @ contact.rotation.T
        assert max(float(np.min(s.inside_margin(corners))) for s in extracted.surfaces
                   if abs(float(s.signed_distance(contact.position))) < 1e-3) >= 0.0
