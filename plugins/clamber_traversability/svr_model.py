"""The learned traversability model of §5.5 (registered as ``svr``): one RBF SVR per (direction, mode).

``traversability=svr [traversability.path=DIR]`` reads ``regressors.npz``
(:mod:`.regressors`, written by ``clamber train traversability``) from
``path``, by default the Talos regressors shipped in this package's
``trained/`` folder (their ``metrics.json`` says how the data was made and
how well they rank held-out windows). Per window it computes the Alg. 5
features with the geometry the regressors were trained on (``text`` or
``robot``, stored in the file), reads each mode's Eq. 5.7 columns and
predicts ``|Γ+|`` in the label's units (a count of start foot pairs); as in
the released code the prediction is clipped (to ``[0, ceiling]``, the
regressor's range) and is 0 wherever S_f(v) = 0.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from clamber.errors import InputError
from clamber.interfaces.base import StrategyConfig
from clamber.interfaces.options import option
from clamber.interfaces.segmenter import CONTACT_MODES
from clamber.interfaces.traversability_model import TraversabilityModel
from clamber.model.types import Environment
from clamber_traversability.features import FeatureSettings, window_features
from clamber_traversability.models import FeatureTraversability
from clamber_traversability.regressors import RBFRegressor, load_regressors

#: the Talos regressors shipped with the package
SHIPPED = Path(__file__).resolve().parent / "trained"


@functools.lru_cache(maxsize=4)
def _load(path: str) -> tuple[dict[str, RBFRegressor], str]:
    file = Path(path) / "regressors.npz"
    if not file.is_file():
        raise InputError(f"traversability.path={path}: no regressors.npz there "
                         f"(make one with `clamber train traversability out={path}`)")
    regressors, geometry = load_regressors(file)
    missing = [f"{d}/{m}" for d in range(len(FeatureTraversability.directions)) for m in CONTACT_MODES
               if f"{d}/{m}" not in regressors]
    if missing:
        raise InputError(f"traversability.path={path}: regressors.npz lacks the regressors {', '.join(missing)}")
    return regressors, geometry


@dataclass
class SVRTraversabilityConfig(StrategyConfig):
    """``path``: the folder of ``regressors.npz`` (null: the shipped Talos models); the contact-point grid and
    covering test of the features (Eq. 5.6, Fig. 5.4) — the trained models used the defaults."""

    name: str = "svr"
    path: str | None = None
    contact_resolution: float = option(0.025, gt=0)
    cover: float = option(0.5, gt=0)


class SVRTraversability(TraversabilityModel):
    """``|Γ+|_pred`` of the trained RBF SVRs (module docstring)."""

    Config = SVRTraversabilityConfig
    directions: ClassVar[np.ndarray] = FeatureTraversability.directions

    def __init__(self, config: SVRTraversabilityConfig, context) -> None:  # type: ignore[no-untyped-def]
        super().__init__(config, context)
        self.regressors, self.geometry = _load(str(config.path or SHIPPED))

    def settings(self) -> FeatureSettings:
        config: SVRTraversabilityConfig = self.config  # type: ignore[assignment]
        return FeatureSettings.of_geometry(self.geometry, self.context.robot,
                                           contact_resolution=config.contact_resolution, cover=config.cover)

    def predict(self, environment: Environment, windows: np.ndarray) -> np.ndarray:
        _, features = window_features(environment, windows, self.settings())
        n, d = features.foot.shape
        out = np.zeros((n, d, len(CONTACT_MODES)))
        for direction in range(d):
            stored = np.column_stack([features.foot[:, direction], features.palm])   # S_f(v), S_p1 … S_p4
            footed = stored[:, 0] > 0.0
            if not footed.any():
                continue
            for mode, name in enumerate(CONTACT_MODES):
                regressor = self.regressors[f"{direction}/{name}"]
                out[footed, direction, mode] = regressor.predict(stored[footed][:, list(regressor.columns)])
        return out
