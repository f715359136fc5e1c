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
from functools import cached_property
from typing import Any, Sequence

import numpy as np

from clamber.interfaces import EdgeCost, StrategyConfig
from clamber.interfaces.capturability_model import CaptureOption, CaptureQueries
from clamber.interfaces.options import option
from clamber.model.types import FEET, HANDS, ActionType, Contact, Stance, State, Transition
from clamber_capturability.disturbances import DisturbanceField
from clamber_capturability.estimators import SWING_SAMPLES, check_arrays, transition_cycles
from clamber_capturability.features import OptionTable, capture_option, encode_states, standing_foot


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

    @cached_property
    def table(self) -> OptionTable:
        """The options' encoded contact part (Fig. 7.3 inputs of a support on one foot)."""
        return OptionTable.of(standing_foot(self.support), self.contacts)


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
        self._encoded = False   # the model takes encoded Fig. 7.3 inputs (``learned``)
        self._poses: CapturePoses | None = None
        self._windows: dict[tuple[int, float], np.ndarray] = {}
        self.queries = 0   # capture queries sent to the model so far
        self.calls = 0     # batched model calls so far

    @property
    def model(self) -> Any:
        """The capturability model, built through the registry on first use."""
        if self._model is None:
            from clamber_capturability.model import LearnedCapturability

            config: CapturabilityCostConfig = self.config  # type: ignore[assignment]
            node = {"name": config.model, **dict(config.model_options)}
            self._model = self.context.strategies.build("capturability", node, self.context)
            self._encoded = isinstance(self._model, LearnedCapturability)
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

    def window(self, region: int, duration: float) -> np.ndarray:
        """P(δ_i, T) of region ``region``'s samples over a check of ``duration`` s (with the
        ``window_probability`` override)."""
        key = (region, duration)
        found = self._windows.get(key)
        if found is None:
            config: CapturabilityCostConfig = self.config  # type: ignore[assignment]
            found = self.field.sets[region].over(duration)
            if config.window_probability is not None:
                found = found * (config.window_probability / max(float(found.sum()), 1e-300))
            self._windows[key] = found
        return found

    def p_success(self, transitions: Sequence[Transition]) -> np.ndarray:
        """P_success(ε) of each transition (Eq. 7.4 or 7.5), one batched model call for the whole batch.

        Array work per expansion: the capture options of each (parent stance, swing foot) are encoded once
        (:class:`CaptureSet`), the checked states of all transitions are arrays
        (:func:`~clamber_capturability.estimators.check_arrays`), and a state shared by several transitions
        (the swing start ``(r(s), l(s))`` of every step of the same foot from the same parent: Eq. 7.5's
        only check, Eq. 7.4's first) is queried once. Every (state, disturbance δ_i, capture option) is one
        row of the model call.
        """
        config: CapturabilityCostConfig = self.config  # type: ignore[assignment]
        out = np.ones(len(transitions))
        moves = [k for k, t in enumerate(transitions)
                 if t.action.type is ActionType.MOVE and t.action.end_effector in FEET]
        if self.field.empty or not moves:
            return out
        steps = [transitions[k] for k in moves]
        index: dict[int, int] = {}
        captures: list[CaptureSet] = []
        set_of = np.empty(len(steps), dtype=np.int64)
        for i, t in enumerate(steps):
            capture = self.poses.of(t.parent.stance, t.action.end_effector)
            set_of[i] = index.setdefault(id(capture), len(captures))
            if set_of[i] == len(captures):
                captures.append(capture)
        transition, com, momentum, duration = check_arrays(transition_cycles(steps, self.context.robot),
                                                           config.estimator, config.swing_samples)
        _, first, inverse = np.unique(np.column_stack([set_of[transition], com, momentum]), axis=0,
                                      return_index=True, return_inverse=True)
        factor = self.state_factors(captures, set_of[transition][first], com[first], momentum[first], duration)
        per_step = np.ones(len(steps))
        np.multiply.at(per_step, transition, factor[inverse.reshape(-1)])
        out[moves] = per_step
        return np.clip(out, 0.0, 1.0)

    def state_factors(self, captures: Sequence[CaptureSet], capture: np.ndarray, com: np.ndarray,
                      momentum: np.ndarray, duration: float) -> np.ndarray:
        """``(S,)`` P_window = 1 − Σ_i P(δ_i, T) e^(−γ n_c,i) of ``S`` checked states (§7.7.1; 1 outside
        every disturbance region), from one model call.

        Parameters
        ----------
        captures
            The capture sets of the batch; ``capture`` ``(S,)`` indexes them per state.
        com, momentum
            ``(S, 3)`` r and l of each state.
        duration
            The window T (s) of every check.
        """
        config: CapturabilityCostConfig = self.config  # type: ignore[assignment]
        factor = np.ones(len(com))
        region = self.field.region_of(com)
        live = np.flatnonzero(region >= 0)
        if not len(live):
            return factor
        regions = sorted(set(region[live].tolist()))
        place = np.full(len(self.field.sets), -1)
        place[regions] = np.arange(len(regions))
        samples = [self.field.sets[k].samples for k in regions]
        sample_start = np.cumsum([0] + [len(d) for d in samples])[:-1]
        all_samples = np.concatenate(samples)
        all_windows = np.concatenate([self.window(k, duration) for k in regions])
        used, capture_of = np.unique(capture[live], return_inverse=True)   # the capture sets queried
        captures = [captures[i] for i in used]
        sizes = np.array([len(c.options) for c in captures])
        table_start = np.cumsum(sizes) - sizes
        # (state, δ_i) pairs, then (state, δ_i, option) rows, in that order
        first_sample = sample_start[place[region[live]]]
        n = np.array([len(d) for d in samples])[place[region[live]]]
        pair_state = np.repeat(np.arange(len(live)), n)
        pair_delta = first_sample[pair_state] + np.arange(len(pair_state)) - np.repeat(np.cumsum(n) - n, n)
        m = sizes[capture_of][pair_state]
        row_pair = np.repeat(np.arange(len(pair_state)), m)
        row_option = np.arange(len(row_pair)) - np.repeat(np.cumsum(m) - m, m)
        table_row = table_start[capture_of[pair_state[row_pair]]] + row_option
        row_state = live[pair_state[row_pair]]
        row_com = com[row_state]
        row_momentum = momentum[row_state] + all_samples[pair_delta][row_pair]
        capturable = self.probability(captures, table_row, row_com, row_momentum) > config.threshold
        n_c = np.bincount(row_pair, weights=capturable, minlength=len(pair_state))
        windows = all_windows[pair_delta]
        factor[live] = 1.0 - np.bincount(pair_state, weights=windows * np.exp(-config.gamma * n_c),
                                         minlength=len(live))
        return factor

    def probability(self, captures: Sequence[CaptureSet], table_row: np.ndarray, com: np.ndarray,
                    momentum: np.ndarray) -> np.ndarray:
        """The model's P(capturable) of the rows ``table_row`` of the batch's capture sets at CoM ``com`` and
        momentum ``momentum`` (``(n, 3)``): one batched call; the ``learned`` model gets them encoded
        (:func:`~clamber_capturability.features.encode_states`), any other as :class:`CaptureQueries`."""
        model = self.model
        self.calls += 1
        self.queries += len(table_row)
        if self._encoded:
            table = OptionTable.concatenate([c.table for c in captures])
            return model.probability_of_inputs(encode_states(table, table_row, com, momentum), len(table_row))
        owner = np.repeat(np.arange(len(captures)), [len(c.options) for c in captures])[table_row]
        contacts = [c for capture in captures for c in capture.contacts]
        queries = CaptureQueries([captures[i].support for i in owner.tolist()],
                                 np.concatenate([c.options for c in captures])[table_row],
                                 [contacts[i] for i in table_row.tolist()], com, momentum, np.zeros((len(com), 3)))
        return np.asarray(model.probability(queries))


def plan_capturability(document: dict[str, Any], w_cap: float) -> dict[str, Any]:
    """The plan's ``stats.capturability``: c_cap per transition and P_success = Π e^(−c_cap) (Eqs. 7.6, 7.7)."""
    c_cap = [float(t["cost"]["terms"].get("capturability", 0.0)) / w_cap if w_cap > 0 else None
             for t in document.get("transitions", [])]
    known = [c for c in c_cap if c is not None]
    p_success = math.exp(-sum(known)) if len(known) == len(c_cap) else None
    return {"c_cap": c_cap, "p_success": p_success}
