"""``clamber evaluate capturability plan.json``: P_success of a plan under its disturbances (§7.8, Fig. 7.7).

The plan is followed in time steps of 0.1 s: each foot transition is a
0.4 s swing on its support followed by a 0.6 s double support on the new
stance (4 + 6 steps, §7.7), with the centroidal states of
:mod:`.estimators` (the swing as in Eq. 7.4; the double support moves the
CoM on to the start of the next swing, over the next support). A palm
``add``/``break`` holds the nominal CoM of its support at rest for 1 s. At
every step every disturbance δ_i ∈ D(r_t) (:mod:`.disturbances`) is applied
and the **optimiser** decides (``labels.capture_feasible``, never the
networks): first zero-step capture on the contacts held, then one-step
capture — in the swing with the capture poses of the swing foot and the free
palms; in double support breaking either foot and placing it at a capture
pose, or adding a free palm (§7.8) — the first success counts. With the
failed step–disturbance pairs ``F``,

    P_success = Π_t (1 − Σ_{i : (t, i) ∈ F} P(δ_i, 0.1))

exactly, and a Monte-Carlo estimate draws ``samples`` runs of the plan, one
disturbance at most per 0.1 s window with the environment's probabilities,
reporting the share of runs that never meet a failed pair with its 95 %
Wilson interval.

The optimiser leaves the angular momentum k free between its ends (only
‖k_T‖ ≈ 0 is required), so a large push can be "captured" by a centroidal
flywheel no body has. ``angular_limit=K`` adds a stricter verdict in the same
pass: a capture also needs the peak ‖k‖ of the optimiser's trajectory ≤ K
(kg·m²/s); both are reported.
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from clamber.app.arguments import Option, parse_arguments
from clamber.interfaces import PlanningContext
from clamber.interfaces.capturability_model import CaptureOption
from clamber.model.robot import RobotModel, load_robot
from clamber.model.types import FEET, ActionType, Contact, Environment, Stance
from clamber_capturability.cost import CapturabilityCostConfig, CapturePoses
from clamber_capturability.disturbances import WINDOW, DisturbanceField
from clamber_capturability.estimators import (
    DOUBLE_SUPPORT,
    SWING,
    TIME_STEP,
    nominal_com,
    step_cycle,
    support_com,
)
from clamber_capturability.labels import ANGULAR_TOLERANCE, capture_problems

OPTIONS = {
    "env": Option(None, str, nullable=True, help="environment file (default: the plan's embedded one)"),
    "samples": Option(10000, int, gt=0, help="Monte-Carlo runs of the plan"),
    "seed": Option(0, int, ge=0, help="seed of the Monte-Carlo draws"),
    "capture_poses": Option(None, int, gt=0, nullable=True,
                            help="most one-step capture poses tried per pair (default: all)"),
    "angular_limit": Option(None, float, gt=0, nullable=True,
                            help="also judge captures with a peak |k| bound (kg m^2/s)"),
    "json": Option(None, str, nullable=True, help="write the report as JSON here ('-': stdout)"),
}
USAGE = "usage: clamber evaluate capturability PLAN.json [env=FILE] [samples=N] [seed=S] [capture_poses=K] [angular_limit=K] [json=OUT]"


@dataclass(frozen=True)
class TimeStep:
    """One 0.1 s step of a followed plan: contacts held, CoM, momentum, and which capture poses apply."""

    transition: int
    phase: str            # swing | double_support | palm
    time_s: float
    held: Stance
    com: np.ndarray
    momentum: np.ndarray
    stance: Stance        # the stance the capture poses are proposed from
    moving: str | None    # the swing foot (swing), None otherwise


def timeline(stances: Sequence[Stance], actions: Sequence[tuple[str, ActionType]], robot: RobotModel) -> list[TimeStep]:
    """The 0.1 s steps of a plan (module docstring): 4 swing + 6 double-support steps per foot transition."""
    swing_steps, support_steps = round(SWING / TIME_STEP), round(DOUBLE_SUPPORT / TIME_STEP)
    out: list[TimeStep] = []
    for k, (ee, kind) in enumerate(actions):
        parent, child = stances[k], stances[k + 1]
        t0 = k * (SWING + DOUBLE_SUPPORT)
        if kind is not ActionType.MOVE or ee not in FEET:
            support = parent if kind is ActionType.ADD else child
            com = nominal_com(support, robot)
            out.extend(TimeStep(k, "palm", t0 + j * TIME_STEP, support, com, np.zeros(3), support, None)
                       for j in range(swing_steps + support_steps))
            continue
        support = parent.without(ee)
        cycle = step_cycle(parent, support, child, robot)
        coms, momenta = cycle.swing_states(swing_steps)
        out.extend(TimeStep(k, "swing", t0 + j * TIME_STEP, support, coms[j], momenta[j], parent, ee)
                   for j in range(swing_steps))
        following = actions[k + 1] if k + 1 < len(actions) else None
        if following is not None and following[1] is ActionType.MOVE and following[0] in FEET:
            target = support_com(child.without(following[0]), robot)
        else:
            target = nominal_com(child, robot)
        coms, momenta = cycle.double_support_states(target, support_steps)
        out.extend(TimeStep(k, "double_support", t0 + SWING + j * TIME_STEP, child, coms[j], momenta[j], child, None)
                   for j in range(support_steps))
    return out


def capture_candidates(step: TimeStep, poses: CapturePoses) -> list[tuple[Stance, Contact]]:
    """One-step captures (contacts held, capture contact) of a step, in a fixed order."""
    if step.moving is not None:   # swing: the swing foot's capture poses, the free palms
        found = poses.of(step.stance, step.moving)
        return [(found.support, c) for c in found.contacts if c is not None]
    out: list[tuple[Stance, Contact]] = []
    palms: dict[tuple[int, ...], Contact] = {}
    for foot in FEET:              # double support: break a foot and place it at a capture pose
        found = poses.of(step.stance, foot)
        for option, contact in zip(found.options.tolist(), found.contacts):
            if option == CaptureOption.OTHER_FOOT:
                out.append((found.support, contact))
            elif contact is not None:
                palms.setdefault(contact.identity, contact)
    out.extend((step.held, palm) for palm in palms.values() if palm.end_effector not in step.held)
    return out


def spread(items: list[Any], limit: int | None) -> list[Any]:
    """At most ``limit`` of ``items``, evenly spaced (all when ``limit`` is None)."""
    if limit is None or len(items) <= limit:
        return items
    return [items[i] for i in np.linspace(0, len(items) - 1, limit).round().astype(int)]


def within(peak: float, bound: float) -> bool:
    """Whether a capture of least peak ‖k‖ ``peak`` (+inf: none capturable) counts under ``bound`` (+inf: any)."""
    return math.isfinite(peak) and peak <= bound


def peak_angular_momentum(held: Stance, capture: Contact | None, com: np.ndarray, momentum: np.ndarray,
                          robot: RobotModel, environment: Environment, bound: float) -> float:
    """The optimiser on one capture (zero-step when ``capture`` is None): the least peak ‖k‖ (kg·m²/s) over
    the capturable solutions of its swing durations, +inf when none is capturable (``labels``' criterion:
    feasible, l_T = 0, ‖k_T‖ ≤ ``ANGULAR_TOLERANCE``). Stops at the first solution with a peak ≤ ``bound``."""
    best = math.inf
    for problem in capture_problems(held, capture, com, momentum, np.zeros(3), robot, environment):
        result = problem.solve()
        if not result.feasible or result.amom is None:
            continue
        norms = np.linalg.norm(result.amom, axis=1)
        if np.all(norms[-2:] <= ANGULAR_TOLERANCE):
            best = min(best, float(norms.max()))
            if within(best, bound):
                break
    return best


def evaluate_plan(document: dict[str, Any], environment: Environment, robot: RobotModel, *, samples: int = 10000,
                  seed: int = 0, capture_poses: int | None = None, angular_limit: float | None = None,
                  registry: Any = None) -> dict[str, Any]:
    """The report of one plan: exact and Monte-Carlo P_success, the failed pairs, their count per phase.

    ``angular_limit`` (kg·m²/s) adds a stricter verdict beside the optimiser's: a capture also needs the
    peak ‖k‖ of its trajectory within the limit (the optimiser leaves k free between its ends); its
    P_success and pairs are reported under ``bounded``.
    """
    from clamber.formats.plan_reader import plan_stances
    from clamber.registry import build_registry

    stances = [Stance(contacts) for contacts in plan_stances(document)]
    actions = [(str(t["end_effector"]), ActionType(t["type"])) for t in document.get("transitions", [])]
    context = PlanningContext(environment, robot, seed, strategies=registry or build_registry())
    poses = CapturePoses(context, dict(CapturabilityCostConfig().capture_transition))
    field = DisturbanceField(environment)
    steps = timeline(stances, actions, robot)
    bound = math.inf if angular_limit is None else float(angular_limit)
    peaks: list[tuple[int, np.ndarray, float, float]] = []   # (step, δ, P(δ, 0.1), least peak ‖k‖)
    for j, step in enumerate(steps):
        found = field.at(step.com)
        if found is None:
            continue
        candidates = None
        for delta, p in zip(found.samples, found.probabilities):
            momentum = step.momentum + delta
            peak = peak_angular_momentum(step.held, None, step.com, momentum, robot, environment, bound)
            if not within(peak, bound):   # zero-step failed: one-step capture poses, the first success counts
                candidates = candidates if candidates is not None else spread(capture_candidates(step, poses),
                                                                              capture_poses)
                for held, contact in candidates:
                    peak = min(peak, peak_angular_momentum(held, contact, step.com, momentum, robot, environment,
                                                           bound))
                    if within(peak, bound):
                        break
            peaks.append((j, delta, float(p), peak))
    report = verdicts(steps, peaks, math.inf, samples, seed)
    report.update(steps=len(steps), transitions=len(actions), time_step_s=TIME_STEP, window_s=WINDOW,
                  disturbed_steps=len({j for j, *_ in peaks}))
    if angular_limit is not None:
        report["bounded"] = {"angular_limit": float(angular_limit), **verdicts(steps, peaks, bound, samples, seed)}
    return report


def verdicts(steps: Sequence[TimeStep], peaks: Sequence[tuple[int, np.ndarray, float, float]], bound: float,
             samples: int, seed: int) -> dict[str, Any]:
    """P_success (exact and Monte Carlo) and the failed pairs when a capture needs a peak ‖k‖ ≤ ``bound``
    (+inf: any capturable solution)."""
    fail = np.zeros(len(steps))
    failed: list[dict[str, Any]] = []
    counts = {"swing": [0, 0], "double_support": [0, 0], "palm": [0, 0]}   # failed, pairs
    for j, delta, p, peak in peaks:
        step = steps[j]
        counts[step.phase][1] += 1
        if within(peak, bound):
            continue
        fail[j] += p
        counts[step.phase][0] += 1
        failed.append({"transition": step.transition, "phase": step.phase, "time_s": round(step.time_s, 3),
                       "disturbance": [float(v) for v in delta], "probability": p})
    exact = float(np.prod(1.0 - fail))
    u = np.random.default_rng(seed).random((samples, len(steps)))
    survived = ~np.any(u < fail[None, :], axis=1)   # a failed pair's disturbance came in its window
    low, high = wilson(int(survived.sum()), samples)
    return {"p_success": exact,
            "monte_carlo": {"samples": samples, "seed": seed, "p_success": float(survived.mean()), "ci95": [low, high]},
            "pairs": {phase: {"failed": c[0], "total": c[1]} for phase, c in counts.items()},
            "failed_pairs": failed}


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def main(argv: Sequence[str]) -> int:
    """P_success of a plan under its environment's disturbances, the optimiser as ground truth (§7.8)."""
    from clamber.formats.environment import load_environment
    from clamber.formats.plan_reader import load_plan_document, plan_environment

    args = parse_arguments(argv, OPTIONS, command="evaluate capturability", positional=1, usage=USAGE)
    path = args.positional[0]
    document = load_plan_document(path)
    o = args.options
    environment = load_environment(o["env"]) if o["env"] else plan_environment(document, path)
    robot_name = str(document.get("robot", {}).get("name", "talos"))
    robot = load_robot(robot_name)
    report = evaluate_plan(document, environment, robot, samples=o["samples"], seed=o["seed"],
                           capture_poses=o["capture_poses"], angular_limit=o["angular_limit"])
    report = {"plan": str(path), "environment": environment.name, **report}
    if o["json"] == "-":
        json.dump(report, sys.stdout, indent=1)
        print()
    else:
        if o["json"]:
            Path(o["json"]).write_text(json.dumps(report, indent=1) + "\n")
        mc = report["monte_carlo"]
        pairs = report["pairs"]
        print(f"{path}: P_success {100 * report['p_success']:.2f} % (Monte Carlo {100 * mc['p_success']:.2f} %, "
              f"95 % CI {100 * mc['ci95'][0]:.2f}-{100 * mc['ci95'][1]:.2f} %, {mc['samples']} runs); failed pairs "
              + ", ".join(f"{phase} {c['failed']}/{c['total']}" for phase, c in pairs.items() if c["total"]))
        if "bounded" in report:
            b = report["bounded"]
            print(f"  with peak |k| <= {b['angular_limit']:g} kg m^2/s: P_success {100 * b['p_success']:.2f} % "
                  f"(Monte Carlo 95 % CI {100 * b['monte_carlo']['ci95'][0]:.2f}-{100 * b['monte_carlo']['ci95'][1]:.2f} %)"
                  "; failed pairs " + ", ".join(f"{phase} {c['failed']}/{c['total']}"
                                                for phase, c in b["pairs"].items() if c["total"]))
        for pair in report["failed_pairs"]:
            print(f"  transition {pair['transition']} {pair['phase']} t = {pair['time_s']:.1f} s: "
                  f"δ = {pair['disturbance']}")
    return 0


__all__ = ["evaluate_plan", "main", "timeline", "wilson", "within"]
