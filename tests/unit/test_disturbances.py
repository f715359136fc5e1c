"""Disturbances of §7.4: Voronoi-cell probabilities (Eq. 7.2), regions, and the environment block's errors."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from clamber.errors import InputError
from clamber.formats.environment import environment_from_document
from clamber.scenes import load_scene, scene_document
from clamber_capturability.disturbances import DisturbanceField, sample_probabilities, voronoi_weights


def brute_force(samples: np.ndarray, center: np.ndarray, size: np.ndarray, n: int = 400_000) -> np.ndarray:
    """Monte-Carlo Voronoi-cell masses: uniform points in the box, each to its nearest sample."""
    rng = np.random.default_rng(7)
    points = center + (rng.random((n, 3)) - 0.5) * size
    nearest = np.argmin(((points[:, None, :] - samples[None]) ** 2).sum(axis=2), axis=1)
    return np.bincount(nearest, minlength=len(samples)) / n


@pytest.mark.parametrize("size", [[40.0, 30.0, 20.0], [40.0, 30.0, 0.0], [0.0, 60.0, 0.0]])
def test_voronoi_weights_match_a_brute_force_estimate(size):
    samples = np.array([[0.0, 46.5, 0.0], [0.0, 55.8, 0.0], [10.0, 65.1, 5.0], [-8.0, 74.4, -3.0]])
    center, size = np.array([0.0, 60.0, 0.0]), np.array(size)
    exact = voronoi_weights(samples, center, size)
    assert exact.sum() == pytest.approx(1.0)
    # 4e5 points: the standard error of a cell mass is at most 0.5 / sqrt(4e5) = 8e-4
    np.testing.assert_allclose(exact, brute_force(samples, center, size), atol=4e-3)


def test_voronoi_weights_of_a_segment_are_interval_lengths():
    samples = np.array([[0.0, 50.0, 0.0], [0.0, 60.0, 0.0], [0.0, 70.0, 0.0], [0.0, 80.0, 0.0]])
    # the segment y in [45, 85]: cells [45, 55], [55, 65], [65, 75], [75, 85]
    np.testing.assert_allclose(voronoi_weights(samples, [0.0, 65.0, 0.0], [0.0, 40.0, 0.0]), [0.25] * 4)
    # y in [40, 80]: [40, 55] 15, [55, 65] 10, [65, 75] 10, [75, 80] 5 of 40
    np.testing.assert_allclose(voronoi_weights(samples, [0.0, 60.0, 0.0], [0.0, 40.0, 0.0]),
                               [15 / 40, 10 / 40, 10 / 40, 5 / 40])


def test_coincident_samples_share_their_cell_and_far_samples_get_nothing():
    samples = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [500.0, 0.0, 0.0]])
    weights = voronoi_weights(samples, [2.5, 0.0, 0.0], [10.0, 10.0, 10.0])   # x in [-2.5, 7.5], bisector x = 5
    np.testing.assert_allclose(weights, [0.5 * 0.75, 0.5 * 0.75, 0.25, 0.0])


def test_window_probabilities_split_evenly_without_a_distribution():
    env = load_scene("rubble_with_wall", 0)
    field = DisturbanceField(env)
    found = field.at([1.0, 0.0, 0.9])
    np.testing.assert_allclose(found.probabilities, [0.0025] * 4)   # P(D_high, 0.1) = 1 %, weight 0.25 each
    np.testing.assert_allclose(found.over(0.4), [(1 - 0.99 ** 4) / 4] * 4)
    assert field.at([1.0, 1.5, 0.9]) is None   # beyond the wall plane y = 1.1


def test_first_region_holds_a_position_and_none_outside():
    env = load_scene("oil_platform")
    field = DisturbanceField(env)
    regions = field.region_of(np.array([[0.0, 0.0, 0.9], [1.7, 0.0, 0.9], [6.0, 0.0, 0.9], [9.0, 0.0, 0.9]]))
    assert regions.tolist() == [0, -1, 1, -1]


def with_disturbance(entry):
    document = copy.deepcopy(scene_document("narrow_flat"))
    document["disturbances"] = [entry]
    return document


GOOD = {"region": {"center": [0.5, 0.0, 1.0], "size": [3.0, 1.5, 2.0]},
        "samples": [[0.0, 55.8, 0.0], [0.0, -55.8, 0.0]], "probability": 0.01}


def test_a_distribution_box_gives_voronoi_weights():
    entry = {**GOOD, "samples": [[0.0, 40.0, 0.0], [0.0, 60.0, 0.0]],
             "distribution": {"center": [0.0, 55.0, 0.0], "size": [0.0, 30.0, 0.0]}}
    (d,) = environment_from_document(with_disturbance(entry)).disturbances
    # y in [40, 70]: cells [40, 50] and [50, 70]
    np.testing.assert_allclose(sample_probabilities(d), [0.01 / 3, 0.02 / 3])


@pytest.mark.parametrize("change, field", [
    ({"samples": []}, "disturbances[0].samples"),
    ({"samples": [[0.0, 1.0]]}, "disturbances[0].samples[0]"),
    ({"probability": 1.5}, "disturbances[0].probability"),
    ({"probability": "often"}, "disturbances[0].probability"),
    ({"region": {"center": [0, 0, 1], "size": [1, -1, 1]}}, "disturbances[0].region.size"),
    ({"region": {"center": [0, 0], "size": [1, 1, 1]}}, "disturbances[0].region.center"),
    ({"region": {"centre": [0, 0, 1], "size": [1, 1, 1]}}, "disturbances[0].region"),
    ({"push": 1}, "disturbances[0]"),
    ({"distribution": {"center": [0, 0, 0], "size": [0, 0, 0]}}, "disturbances[0].distribution.size"),
    ({"distribution": {"center": [0, 0, 0], "size": [1, -2, 0]}}, "disturbances[0].distribution.size"),
    ({"distribution": {"center": [0, 0, 0], "spread": [1, 1, 1]}}, "disturbances[0].distribution"),
    ({"distribution": [1, 2, 3]}, "disturbances[0].distribution"),
])
def test_malformed_disturbance_blocks_name_the_field(change, field):
    with pytest.raises(InputError) as raised:
        environment_from_document(with_disturbance({**GOOD, **change}))
    assert field in str(raised.value)


def test_a_malformed_block_is_exit_2_naming_the_field(tmp_path, capsys):
    from clamber.app.cli import main

    path = tmp_path / "pushed.yaml"
    path.write_text(yaml.safe_dump(with_disturbance({**GOOD, "probability": -0.1})))
    assert main(["plan", f"env={path}", f"out={tmp_path / 'p.json'}", "plot=null"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("clamber: error:") and "disturbances[0].probability" in line and str(path) in line


def test_regions_are_drawn_in_plot_pictures_and_the_viewer(tmp_path):
    import base64
    import json
    import re

    import umsgpack
    from PIL import Image

    from clamber.app.cli import main
    from clamber.app.plot import plot_environment

    env = load_scene("oil_platform_y_wind")
    plot_environment(env, tmp_path / "pushed.png")
    calm = environment_from_document({k: v for k, v in env.document.items() if k != "disturbances"})
    plot_environment(calm, tmp_path / "calm.png")

    def orange(name):   # the arrows and dotted outlines: #e67e22
        pixels = np.asarray(Image.open(tmp_path / name).convert("RGB"), dtype=int)
        return int(np.sum(np.all(np.abs(pixels - [230, 126, 34]) < 40, axis=-1)))

    assert orange("pushed.png") > 100 + orange("calm.png")
    plan = {"format": "clamber.plan/1", "status": "no_plan", "message": "", "robot": {"name": "talos"},
            "environment": {"name": env.name, "sha256": env.sha256, "document": env.document},
            "stances": [{"contacts": {ee: {"position": c.position.tolist(), "quaternion": c.quaternion.tolist(),
                                           "surface": c.surface} for ee, c in env.start.contacts.items()}}],
            "transitions": []}
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    page = tmp_path / "plan.html"
    assert main(["view", str(tmp_path / "plan.json"), f"out={page}"]) == 0
    paths = {str(umsgpack.unpackb(base64.b64decode(m)).get("path"))
             for m in re.findall(r'"([A-Za-z0-9+/]{40,}={0,2})"', page.read_text())}
    assert {f"/disturbances/region_{k}" for k in range(3)} <= paths
