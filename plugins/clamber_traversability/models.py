"""The untrained traversability baseline: ``|Γ+|`` predicted directly from the window features (Eqs. 5.6–5.7).

:class:`FeatureTraversability` (registered as ``features``) is **not** the
learned model of §5.5: it has no regressor and no labels. It is a monotone
function of the Alg. 5 features that stands in for the SVR until labels
(Alg. 4) are generated, so that the guiding path and the segmentation run
end to end. With

* ``q_f = S_f(v) / |A(v)|`` the foot score as a fraction of an open floor's
  (every foot score 1), and
* ``q_l = (S_p1 + S_p2) / R``, ``q_r = (S_p3 + S_p4) / R`` (clipped to 1) the
  palm scores as a fraction of one hand's ``R`` rays,

the predicted number of useful foot combinations is ``|Γ| · q_m`` where
``|Γ|`` counts the window's feasible start combinations (Eq. 5.5, both feet
on a non-zero score) and ``q_m`` the chance that one of the mode's end
effectors finds its contacts: ``q_f`` for feet only and ``1 − (1 − q_f) Π (1
− q_palm)`` over the mode's palms (a palm can make up for missing
footholds). As in the released code a window whose foot score is 0 predicts 0
whatever the mode. An open floor gives ``|Γ|`` (all 111 combinations of the
core's step model), a window with no foothold 0.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from clamber.interfaces.base import StrategyConfig
from clamber.interfaces.options import option
from clamber.interfaces.traversability_model import TraversabilityModel
from clamber.model.types import Environment
from clamber_traversability.features import FeatureSettings, WindowFeatures, window_features
from clamber_traversability.step_model import window_moves

#: The torso grid of the features (m): the directions ``v`` are its window cells.
TORSO_RESOLUTION = FeatureSettings().torso_resolution


def _directions() -> np.ndarray:
    moves = window_moves(TORSO_RESOLUTION) * TORSO_RESOLUTION
    return np.column_stack([moves, np.zeros(len(moves))])


@dataclass
class FeatureTraversabilityConfig(StrategyConfig):
    """Options of the baseline: the contact-point grid of Eq. 5.6, the covering test of Fig. 5.4, and whose
    geometry the features use (``text``: the dissertation's radii and shoulders; ``robot``: the context's robot,
    :meth:`FeatureSettings.from_robot`)."""

    name: str = "features"
    contact_resolution: float = option(0.025, gt=0)
    cover: float = option(0.5, gt=0)
    geometry: str = option("text", choices=("text", "robot"))


class FeatureTraversability(TraversabilityModel):
    """The untrained baseline ``|Γ+|_pred = |Γ| · q_m`` of the module docstring (not the §5.5 SVR)."""

    Config = FeatureTraversabilityConfig
    directions: ClassVar[np.ndarray] = _directions()

    def settings(self) -> FeatureSettings:
        config: FeatureTraversabilityConfig = self.config  # type: ignore[assignment]
        return FeatureSettings.of_geometry(config.geometry, self.context.robot,
                                           contact_resolution=config.contact_resolution, cover=config.cover)

    def predict(self, environment: Environment, windows: np.ndarray) -> np.ndarray:
        computer, features = window_features(environment, windows, self.settings())
        rays = len(computer.settings.palm_pitch_deg) * len(computer.settings.palm_yaw_deg)
        return predict_from_features(features, np.bincount(computer.tuples.direction,
                                                           minlength=len(self.directions)), rays)


def predict_from_features(features: WindowFeatures, tuples_per_direction: np.ndarray, rays: int) -> np.ndarray:
    """``(n, D, M)`` ``|Γ| · q_m`` of the module docstring."""
    q_f = features.foot / np.maximum(tuples_per_direction, 1)[None, :]
    q_left = np.minimum((features.palm[:, 0] + features.palm[:, 1]) / rays, 1.0)[:, None]
    q_right = np.minimum((features.palm[:, 2] + features.palm[:, 3]) / rays, 1.0)[:, None]
    miss = 1.0 - q_f
    fraction = np.stack([q_f, 1.0 - miss * (1.0 - q_left), 1.0 - miss * (1.0 - q_right),
                         1.0 - miss * (1.0 - q_left) * (1.0 - q_right)], axis=2)
    fraction = np.where(features.foot[:, :, None] > 0.0, fraction, 0.0)
    return features.combinations[:, None, None] * fraction
