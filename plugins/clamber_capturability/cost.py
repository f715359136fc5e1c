"""The disturbance-robust edge cost of §7.7: Δg = d + w_s + w_cap c_cap (Eq. 7.3).

For a transition ``ε(s, s')`` the capturability cost is

    c_cap = −log P_success(ε)                                     (Eq. 7.7, capped at 100)

with P_success(ε) from Swing Phase Discretization (Eq. 7.4) or Worst-case
CoM (Eq. 7.5), the centroidal states of :mod:`.estimators`. Each checked
state ``(r, l)`` meets the disturbances ``D(r)`` of :mod:`.disturbances` over
its window; with ``n_c,i`` the number of capture options the capturability
model calls capturable (P > ``threshold``) after ``δ_i`` (zero-step
included),

    P_reject(r, l, δ_i) = 1 − exp(−γ n_c,i)                        (§7.7.1)
    P_window = (1 − Σ_i P(δ_i, T)) + Σ_i P(δ_i, T) P_reject = 1 − Σ_i P(δ_i, T) e^(−γ n_c,i)

(no disturbance is always rejected; at most one per window, Eq. 7.2) and
P_success(ε) is the product over the transition's checked states. The
capture options of a support are the zero-step option, the capture steps of
the swing foot and the palm contacts of the free hands, from a
contact-projection transition model with the capture step set
(``capture_transition``, built through the registry). All queries of one
expansion go to the model in one batched call. This strategy gives the term
``capturability`` = w_cap c_cap; ``d`` and ``w_s`` come from the distance cost
beside it (``edge_cost=[distance_ch6,capturability_ch7]``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from clamber.interfaces import EdgeCost, StrategyConfig
from clamber.interfaces.capturability_model import CaptureOption, CaptureQueries
from clamber.interfaces.options import option
from clamber.model.types import FEET, HANDS, ActionType, Contact, Stance, State, Transition
from clamber_capturability.disturbances import DisturbanceField
from clamber_capturability.estimators import SWING_SAMPLES, checks, transition_cycle
from clamber_capturability.features import capture_option


@dataclass
class CapturabilityCostConfig(StrategyConfig):
    """Options of Eq. 7.3's capturability term (defaults of §7.8).

    Attributes
    ----------
    model, model_options
        Registry name of the capturability model (group ``capturability``) and its options
        (e.g. ``{models: <folder>}`` for ``learned``).
    estimator
        ``swing`` (Eq. 7.4) or ``worst_case`` (Eq. 7.5).
    w_cap, gamma
        w_cap of Eq. 7.3 (1000) and γ of P_reject (0.1).
    swing_samples
        n_t of Eq. 7.4 (4).
    window_probability
        P(D, T) of one check, overriding the environment's (``None``: from the
        environment, 1 − (1 − p)^(T/0.1)); the released code uses 0.1 for the
        worst case and 0.026 per swing sample.
    c_cap_max
        Cap of c_cap (100, the released code).
    threshold
        A capture option counts in n_c when the model's probability exceeds it.
    capture_transition
        Options of the ``contact_projection`` transition model that proposes
        the capture poses (foot steps of the swing foot, palm rays of the free hands).
    """

    name: str = "capturability"
    model: str = "learned"
    model_options: dict[str, Any] = field(default_factory=dict)
    estimator: str = option("swing", choices=("swing", "worst_case"))
    w_cap: float = option(1000.0, ge=0)
    gamma: float = option(0.1, gt=0)
    swing_samples: int = option(SWING_SAMPLES, ge=1)
    window_probability: float | None = option(None, ge=0, le=1)
    c_cap_max: float = option(100.0, gt=0)
    threshold: float = option(0.5, ge=0, le=1)
    capture_transition: dict[str, Any] = field(default_factory=lambda: {
        "step_x": [-0.2, 0.0, 0.2, 0.4], "step_y": [0.15, 0.3, 0.45], "step_yaw_deg": [0.0],
        "palms": True, "palm_azimuth_deg": [0.0, 45.0], "palm_elevation_deg": [-20.0, 0.0, 20.0]})


@dataclass(frozen=True)
class CaptureSet:
    """The capture options of one support: Fig. 7.3 option and capture contact (``None``: zero-step)."""

    support: Stance
    options: np.ndarray
    contacts: tuple[Contact | None, ...]


class CapturePoses:
    """Capture options of the supports of foot transitions, from a contact-projection model (§7.7.1, Fig. 7.2b)."""

    def __init__(self, context: Any, transition_options: dict[str, Any]) -> None:
        node = {"name": "contact_projection", **transition_options}
        self.model = context.strategies.build("transition", node, context)
        self._cache: dict[tuple[Any, str], CaptureSet] = {}

    def of(self, stance: Stance, moving: str) -> CaptureSet:
        """Options when ``moving`` leaves ``stance``: zero-step, the steps of ``moving`` (a foot), free palms."""
        key = (stance.key(), moving)
        found = self._cache.get(key)
        if found is not None:
            return found
        standing = next(f for f in FEET if f != moving)
        support = stance.without(moving)
        options, contacts = [CaptureOption.ZERO_STEP], [None]
        for t in self.model.candidates(State(stance, standing)):
            ee = t.action.end_effector
            if t.action.type is ActionType.MOVE and ee == moving:
                options.append(CaptureOption.OTHER_FOOT)
            elif t.action.type is ActionType.ADD and ee in HANDS:
                options.append(capture_option(standing, ee))
            else:
                continue
            contacts.append(t.contact)
        found = self._cache[key] = CaptureSet(support, np.array(options, dtype=int), tuple(contacts))
        return found


class CapturabilityCost(EdgeCost):
    """Eq. 7.3's ``capturability`` term, w_cap c_cap, for a batch of foot transitions."""

    Config = CapturabilityCostConfig

    def __init__(self, config: CapturabilityCostConfig, context: Any) -> None:
        super().__init__(config, context)
        self.field = DisturbanceField(context.environment)
        self._model = None
        self._poses: CapturePoses | None = None
        self.queries = 0   # capture queries sent to the model so far
        self.calls = 0     # batched model calls so far

    @property
    def model(self) -> Any:
        """The capturability model, built through the registry on first use."""
        if self._model is None:
            config: CapturabilityCostConfig = self.config  # type: ignore[assignment]
            node = {"name": config.model, **dict(config.model_options)}
            self._model = self.context.strategies.build("capturability", node, self.context)
        return self._model

    @property
    def poses(self) -> CapturePoses:
        if self._poses is None:
            self._poses = CapturePoses(self.context, dict(self.config.capture_transition))
        return self._poses

    def terms(self, transitions: Sequence[Transition]) -> dict[str, np.ndarray]:
        config: CapturabilityCostConfig = self.config  # type: ignore[assignment]
        return {"capturability": config.w_cap * self.c_cap(transitions)}

    def c_cap(self, transitions: Sequence[Transition]) -> np.ndarray:
        """c_cap = min(−log P_success(ε), c_cap_max) of each transition (Eq. 7.7)."""
        config: CapturabilityCostConfig = self.config  # type: ignore[assignment]
        with np.errstate(divide="ignore"):
            cost = -np.log(self.p_success(transitions))
        return np.minimum(cost, config.c_cap_max) + 0.0

    def p_success(self, transitions: Sequence[Transition]) -> np.ndarray:
        """P_success(ε) of each transition (Eq. 7.4 or 7.5), one batched model call for the whole batch.

        A checked state shared by several transitions (the swing start ``(r(s), l(s))`` of every step of
        the same foot from the same parent: Eq. 7.5's only check, Eq. 7.4's first) is queried once.
        """
        config: CapturabilityCostConfig = self.config  # type: ignore[assignment]
        out = np.ones(len(transitions))
        if self.field.empty or not transitions:
            return out
        robot = self.context.robot
        unique: dict[tuple[Any, ...], int] = {}
        states: list[tuple[CaptureSet, np.ndarray, np.ndarray, float]] = []
        members: list[list[int]] = []
        for k, t in enumerate(transitions):
            if t.action.type is not ActionType.MOVE or t.action.end_effector not in FEET:
                continue
            capture = self.poses.of(t.parent.stance, t.action.end_effector)
            for test in checks([transition_cycle(t, robot)], config.estimator, config.swing_samples):
                key = (id(capture), test.com.tobytes(), test.momentum.tobytes(), test.duration)
                slot = unique.setdefault(key, len(states))
                if slot == len(states):
                    states.append((capture, test.com, test.momentum, test.duration))
                    members.append([])
                members[slot].append(k)
        blocks = []   # (state slot, window probabilities (k,), options m)
        standing: list[Stance] = []
        options, contacts, coms, momenta = [], [], [], []
        for slot, (capture, com, momentum, duration) in enumerate(states):
            found = self.field.at(com)
            if found is None:
                continue
            window = found.over(duration)
            if config.window_probability is not None:
                window = window * (config.window_probability / max(float(window.sum()), 1e-300))
            m, n = len(capture.options), len(found.samples)
            blocks.append((slot, window, m))
            standing.extend([capture.support] * (m * n))
            options.append(np.tile(capture.options, n))
            contacts.extend(capture.contacts * n)
            coms.append(np.repeat(com[None], m * n, axis=0))
            momenta.append(np.repeat(momentum + found.samples, m, axis=0))
        if not blocks:
            return out
        queries = CaptureQueries(standing, np.concatenate(options), contacts, np.vstack(coms), np.vstack(momenta),
                                 np.zeros((len(standing), 3)))
        capturable = np.asarray(self.model.probability(queries)) > config.threshold
        self.calls += 1
        self.queries += len(standing)
        start = 0
        for slot, window, m in blocks:
            n_c = capturable[start:start + m * len(window)].reshape(len(window), m).sum(axis=1)
            start += m * len(window)
            out[members[slot]] *= 1.0 - float(np.sum(window * np.exp(-config.gamma * n_c)))
        return np.clip(out, 0.0, 1.0)


def plan_capturability(document: dict[str, Any], w_cap: float) -> dict[str, Any]:
    """The plan's ``stats.capturability``: c_cap per transition and P_success = Π e^(−c_cap) (Eqs. 7.6, 7.7)."""
    c_cap = [float(t["cost"]["terms"].get("capturability", 0.0)) / w_cap if w_cap > 0 else None
             for t in document.get("transitions", [])]
    known = [c for c in c_cap if c is not None]
    p_success = math.exp(-sum(known)) if len(known) == len(c_cap) else None
    return {"c_cap": c_cap, "p_success": p_success}
