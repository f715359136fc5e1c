"""Fig. 6.9 motion measures (clamber_dynamics.trajectory_metrics) on real and hand-made trajectories."""
from __future__ import annotations

import math

import numpy as np
import pytest

from clamber.model.geometry import frame_from_normal_and_heading
from clamber.formats.plan import stance_document
from clamber.model.robot import load_robot
from clamber.model.types import LEFT_FOOT, RIGHT_FOOT, ActionType, Contact, Stance
from clamber.physics.centroidal import OptimizerSettings, dynamics_document
from clamber_dynamics.sequence import sequence_problem
from clamber_dynamics.trajectory_metrics import cop_clearances, result_metrics, robot_sizes, trajectory_metrics

ROBOT = load_robot("talos")
SIZES = robot_sizes(ROBOT)
S45 = math.sqrt(0.5)


def _stance(left=(0.0, 0.1, 0.0), right=(0.0, -0.1, 0.0), normal=(0.0, 0.0, 1.0), heading=0.0) -> Stance:
    rotation = frame_from_normal_and_heading(np.array(normal, dtype=float), heading)
    return Stance({LEFT_FOOT: Contact(LEFT_FOOT, np.array(left, dtype=float), rotation, 0),
                   RIGHT_FOOT: Contact(RIGHT_FOOT, np.array(right, dtype=float), rotation, 0)})


def test_standing_still_has_zero_momenta_and_the_cop_at_the_foot_centre() -> None:
    # The optimizer's optimum for standing still: l = k = 0, half the weight on each foot, CoP at the
    # footprint centre (the z_w term, Eq. 6.5, is the only one that depends on z) -> clearance = l_y / 2.
    stance = _stance()
    result = sequence_problem([stance], [], ROBOT, OptimizerSettings()).solve()
    assert result.feasible
    metrics = result_metrics(result, [stance], ROBOT)
    for key in ("lmom", "lmom_rate", "amom", "amom_rate"):
        assert metrics[key]["max"] < 1e-4 and 0.0 <= metrics[key]["mean"] <= metrics[key]["max"]
    half_width = 0.5 * ROBOT.end_effectors[LEFT_FOOT].size[1]
    assert half_width == pytest.approx(0.06)
    assert metrics["cop_clearance"]["n"] == 2 * len(result.in_contact)
    assert metrics["cop_clearance"]["mean"] == pytest.approx(half_width, abs=1e-5)
    assert metrics["cop_clearance"]["min"] == pytest.approx(half_width, abs=1e-5)
    assert metrics["cop_clearance"]["edge_fraction"] == 0.0


def test_a_turning_step_on_a_slope_agrees_with_the_result_arrays() -> None:
    # Tilted, yawed contacts: the clearance is taken in each contact's frame, so a world-frame
    # mistake would show as a clearance outside [0, l_y / 2].
    normal = (np.sin(0.2), 0.0, np.cos(0.2))
    parent = _stance(normal=normal, heading=0.3)
    rotation = parent[LEFT_FOOT].rotation
    child = parent.replace(Contact(LEFT_FOOT, parent[LEFT_FOOT].position + rotation @ [0.25, 0.0, 0.0],
                                   rotation, 0))
    result = sequence_problem([parent, child], [(LEFT_FOOT, ActionType.MOVE)], ROBOT, OptimizerSettings()).solve()
    assert result.feasible
    metrics = result_metrics(result, [parent, child], ROBOT)
    assert metrics["lmom"]["max"] == pytest.approx(np.linalg.norm(result.lmom, axis=1).max())
    rates = np.linalg.norm(np.diff(result.amom, axis=0), axis=1) / result.dt
    assert metrics["amom_rate"]["max"] == pytest.approx(rates.max())
    assert metrics["amom_rate"]["mean"] == pytest.approx(rates.mean())
    assert metrics["lmom"]["max"] > 1.0                     # it does move
    clearance = cop_clearances(dynamics_document(result), [parent, child], SIZES)
    assert len(clearance) == sum(len(names) for names in result.in_contact)
    assert np.all(clearance >= -1e-6) and np.all(clearance <= 0.06 + 1e-6)
    # the plan-file form of the stances (quaternions) gives the same numbers
    as_file = trajectory_metrics(dynamics_document(result), [stance_document(parent), stance_document(child)], SIZES)
    assert as_file["cop_clearance"] == pytest.approx(metrics["cop_clearance"])


def test_hand_made_block_with_known_values() -> None:
    stances = [
        {"contacts": {"left_foot": {"position": [1.0, 0.0, 0.0], "quaternion": [0, 0, 0, 1], "surface": 0},
                      # palm on a wall: contact y -> world z, contact normal -> world -y
                      "right_hand": {"position": [0.0, 1.0, 1.0], "quaternion": [S45, 0, 0, S45], "surface": 1}}},
        # the foot yawed by 90 degrees: contact x -> world y
        {"contacts": {"left_foot": {"position": [2.0, 0.0, 0.0], "quaternion": [0, 0, S45, S45], "surface": 0}}},
    ]
    block = {
        "dt": 0.5,
        "linear_momentum": [[0, 0, 0], [3, 4, 0], [0, 0, 0]],
        "angular_momentum": [[0, 0, 0], [0, 0, 1], [0, 0, 3]],
        "cop": {"left_foot": [[1.05, 0.0, 0.0], [2.0, 0.09, 0.0]],
                "right_hand": [[0.02, 1.0, 0.97], [0.0, 0.0, 0.0]]},
        "stance": [0, 1],
        "in_contact": [["right_hand", "left_foot"], ["left_foot"]],
    }
    metrics = trajectory_metrics(block, stances, SIZES)
    assert metrics["lmom"] == pytest.approx({"mean": 5 / 3, "max": 5.0})
    assert metrics["lmom_rate"] == pytest.approx({"mean": 10.0, "max": 10.0})
    assert metrics["amom"] == pytest.approx({"mean": 4 / 3, "max": 3.0})
    assert metrics["amom_rate"] == pytest.approx({"mean": 3.0, "max": 4.0})
    # foot (0.20 x 0.12): z = (0.05, 0) -> 0.05; palm (0.09 x 0.10): z = (0.02, -0.03) -> 0.02;
    # yawed foot: z = (0.09, 0) -> 0.01 (read in world axes it would be 0.06 - 0.09 < 0)
    assert cop_clearances(block, stances, SIZES) == pytest.approx([0.05, 0.02, 0.01])
    assert metrics["cop_clearance"] == pytest.approx({"mean": 0.08 / 3, "min": 0.01, "n": 3, "edge_fraction": 0.0})
    wide = trajectory_metrics(block, stances, SIZES, edge_tolerance=0.015)
    assert wide["cop_clearance"]["edge_fraction"] == pytest.approx(1 / 3)
