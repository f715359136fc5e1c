"""Ground-truth capturability by the core's centroidal optimiser (§7.3, §7.5).

A capture problem starts from the post-disturbance state ``(r₀, l₀, k₀)`` on
the standing contacts (Eq. 7.2: ``l₀ = l_b + δ``). It is *capturable* when
the fixed-timing centroidal problem of :mod:`clamber.physics.centroidal`
(Eqs. 6.3–6.5) has a solution that satisfies every constraint and ends with
zero linear and angular momentum (``l_T = k_T = 0``):

* zero-step (:attr:`CaptureOption.ZERO_STEP`): the standing contacts alone
  for :data:`SETTLE_STEPS` time steps;
* one-step: the standing contacts alone during a swing of 0.2, 0.4 or 0.6 s,
  then the standing contacts and the capture contact for
  :data:`SETTLE_STEPS` steps; any swing duration that succeeds counts.

The robot must end at rest: ``l_{T-1} = l_T = 0`` are hard constraints
(``stop_at_end``, ``terminal_rest``), so the last step is a static
equilibrium; ``k_{T-1} = k_T = 0`` are linearised rows of every SCP solve
(``terminal_rest``) and the exactly integrated ``k`` of the result must lie
within :data:`ANGULAR_TOLERANCE` at both samples. The final CoM is free within a loose box
(:data:`CAPTURE_BOX`) about the final feet at the robot's CoM height: the
kinematic limits, not the box, bound where the robot may stop.
"""
from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Iterable, Iterator, Sequence

import numpy as np

from clamber.interfaces.capturability_model import CaptureOption, CaptureQueries
from clamber.model.types import FEET, Contact, Stance
from clamber.physics.centroidal import CentroidalProblem, OptimizerSettings, Phase, contact_specs

if TYPE_CHECKING:
    from clamber.model.robot import RobotModel
    from clamber.model.types import Environment

#: time steps (of 0.2 s) on the final contacts after the capture contact is made (1.0 s)
SETTLE_STEPS = 5
#: swing durations (s) tried for a one-step capture (§7.5)
SWING_DURATIONS = (0.2, 0.4, 0.6)
#: largest ‖k_T‖ (kg·m²/s) accepted as "angular momentum zero at the end"
ANGULAR_TOLERANCE = 0.5
#: half sizes (m) of the box about the final feet + CoM height holding the final CoM
CAPTURE_BOX = (0.4, 0.4, 0.3)
#: SCP iterations per capture solve (the seed runs its kino-dynamic loop three times)
CAPTURE_ITERATIONS = 10


def capture_settings(base: OptimizerSettings | None = None) -> OptimizerSettings:
    """The optimiser settings of a capture problem: §6.7's, with :data:`CAPTURE_BOX` and :data:`CAPTURE_ITERATIONS`."""
    return replace(base or OptimizerSettings(), final_box=CAPTURE_BOX, max_iterations=CAPTURE_ITERATIONS)


def _final_center(standing: Stance, capture: Contact | None, robot: "RobotModel") -> np.ndarray:
    feet = [c.position for c in standing] + ([capture.position] if capture is not None and
                                              capture.end_effector in FEET else [])
    return np.mean(np.asarray(feet, dtype=float), axis=0) + np.array([0.0, 0.0, robot.com_height])


def capture_problems(standing: Stance, capture: Contact | None, com: np.ndarray, linear_momentum: np.ndarray,
                     angular_momentum: np.ndarray, robot: "RobotModel", environment: "Environment | None" = None,
                     swing_durations: Sequence[float] = SWING_DURATIONS,
                     settings: OptimizerSettings | None = None) -> Iterator[CentroidalProblem]:
    """The fixed-timing problems of one capture query (one for zero-step, one per swing duration otherwise).

    Built one at a time as the iterator is advanced, so a caller that stops at
    the first success never builds the others.
    """
    settings = settings or capture_settings()
    held = contact_specs(standing, robot, environment)
    centre = _final_center(standing, capture, robot)
    velocity = np.asarray(linear_momentum, dtype=float) / robot.mass
    if capture is None:
        phase_lists: Iterable[list[Phase]] = [[Phase(held, SETTLE_STEPS)]]
    else:
        final = held + contact_specs(Stance({capture.end_effector: capture}), robot, environment)
        phase_lists = ([Phase(held, max(int(round(duration / settings.dt)), 1), 0), Phase(final, SETTLE_STEPS, 1)]
                       for duration in swing_durations)
    for phases in phase_lists:
        yield CentroidalProblem(phases, robot.mass, np.asarray(com, dtype=float), velocity, centre, True,
                                settings, terminal_rest=True, initial_angular_momentum=angular_momentum)


def captured(problem: CentroidalProblem) -> bool:
    """Whether ``problem`` (built by :func:`capture_problems`) is solved with ``l_T = 0`` and ``k_T ≈ 0``."""
    result = problem.solve()
    if not result.feasible or result.amom is None:
        return False
    return bool(np.all(np.linalg.norm(result.amom[-2:], axis=1) <= ANGULAR_TOLERANCE))


def capture_feasible(queries: CaptureQueries, robot: "RobotModel", environment: "Environment | None" = None,
                     swing_durations: Sequence[float] = SWING_DURATIONS,
                     settings: OptimizerSettings | None = None) -> np.ndarray:
    """``(n,)`` bool: whether each capture query is capturable by the optimiser (§7.3, §7.5).

    Parameters
    ----------
    queries
        The capture problems (world frame); ``k₀`` is honoured (zero in §7.5's data).
    robot
        The robot (mass, CoM height, footprints).
    environment
        For the surfaces' friction (μ = min(0.5, the surface's)); ``None``: μ = 0.5.
    swing_durations
        Swing durations (s) tried for one-step options, in order; the first success stops.
    settings
        Optimiser settings (default :func:`capture_settings`).
    """
    out = np.zeros(len(queries.standing), dtype=bool)
    for i, (standing, option, capture) in enumerate(zip(queries.standing, np.asarray(queries.option).tolist(),
                                                        queries.capture)):
        if option != CaptureOption.ZERO_STEP and capture is None:
            raise ValueError(f"capture query {i}: a one-step option without a capture contact")
        problems = capture_problems(standing, capture, queries.com[i], queries.linear_momentum[i],
                                    queries.angular_momentum[i], robot, environment, swing_durations, settings)
        out[i] = any(captured(problem) for problem in problems)
    return out


__all__ = ["ANGULAR_TOLERANCE", "CAPTURE_BOX", "SETTLE_STEPS", "SWING_DURATIONS", "capture_feasible",
           "capture_problems", "capture_settings", "captured"]
