"""The trained §5.5 regressors in a version-independent form: RBF support-vector regression in numpy.

An RBF SVR (scikit-learn's ``SVR(kernel="rbf")``, the released code's model)
predicts, for a feature vector ``x`` (the mode's Eq. 5.7 columns),

    f(x) = y_lo + y_span · (Σ_i α_i exp(−γ ‖s(x) − sv_i‖²) + b),    s(x) = (t(x) − x_lo) / x_span

(``t`` the identity, or ``log(1 + x)`` where the model was fit on log features) with the support vectors ``sv_i``, dual coefficients ``α_i``, intercept ``b``
and kernel width ``γ`` of the fit and the min–max scaling of X and y (the
identity where the model was fit unscaled). :class:`RBFRegressor` holds
exactly these arrays, so a shipped model is an ``.npz`` of numbers that any
NumPy reads — no pickle of a scikit-learn object, which another version may
refuse to load. :func:`save_regressors` / :func:`load_regressors` write and
read a whole set, keyed ``"<direction>/<mode>"`` as the trainer names them.

A regressor also keeps its ``ceiling``: predictions are clipped to
``[0, ceiling]`` (the released code clips its scaled prediction to [0, 1]);
the trainer sets it to the prediction at an open floor for the feet mode (no
window is more traversable than an open floor, whatever the RBF's ripples)
and to the largest training label for a palm mode.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

REGRESSORS_FORMAT = "clamber.traversability-svr/1"
#: rows of the kernel matrix evaluated at once (bounds the memory of a batched prediction)
_CHUNK = 4096


@dataclass(frozen=True)
class RBFRegressor:
    """One fitted RBF SVR with its scaling (module docstring); ``columns`` are the stored feature columns."""

    support_vectors: np.ndarray   # (k, d) in scaled feature space
    dual_coef: np.ndarray         # (k,) α_i
    intercept: float              # b
    gamma: float                  # γ of exp(−γ‖·‖²)
    x_lo: np.ndarray              # (d,) min–max scaling of X (0 for unscaled)
    x_span: np.ndarray            # (d,) (1 for unscaled; 1 where a column is constant)
    y_lo: float
    y_span: float
    ceiling: float
    columns: tuple[int, ...]
    log_features: bool = False    # t(x) = log(1 + x) before the scaling

    @classmethod
    def from_svr(cls, svr: Any, x_lo: np.ndarray, x_span: np.ndarray, y_lo: float, y_span: float,
                 columns: tuple[int, ...], ceiling: float = np.inf, log_features: bool = False) -> "RBFRegressor":
        """The arrays of a fitted ``sklearn.svm.SVR(kernel="rbf")`` (its ``_gamma``: ``scale`` resolved)."""
        if svr.kernel != "rbf":
            raise ValueError(f"only RBF SVRs are stored, got kernel={svr.kernel!r}")
        return cls(np.asarray(svr.support_vectors_, dtype=float), np.asarray(svr.dual_coef_, dtype=float).ravel(),
                   float(np.ravel(svr.intercept_)[0]), float(svr._gamma), np.asarray(x_lo, dtype=float),
                   np.asarray(x_span, dtype=float), float(y_lo), float(y_span), float(ceiling), tuple(columns),
                   bool(log_features))

    def raw(self, x: np.ndarray) -> np.ndarray:
        """``f(x)`` unclipped for ``x`` ``(n, d)`` (the mode's columns), batched in chunks."""
        x = np.asarray(x, dtype=float).reshape(-1, len(self.x_lo))
        x = ((np.log1p(x) if self.log_features else x) - self.x_lo) / self.x_span
        out = np.empty(len(x))
        scaled = (2.0 * self.gamma) * self.support_vectors.T                   # (d, k)
        sv_sq = self.gamma * np.einsum("ij,ij->i", self.support_vectors, self.support_vectors)
        for start in range(0, len(x), _CHUNK):
            part = x[start:start + _CHUNK]
            # −γ‖x − sv‖² = 2γ x·sv − γ‖x‖² − γ‖sv‖², in place (never above 0)
            exponent = part @ scaled
            exponent -= self.gamma * np.einsum("ij,ij->i", part, part)[:, None]
            exponent -= sv_sq[None, :]
            np.minimum(exponent, 0.0, out=exponent)
            out[start:start + _CHUNK] = np.exp(exponent, out=exponent) @ self.dual_coef
        return self.y_lo + self.y_span * (out + self.intercept)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """``f(x)`` clipped to ``[0, ceiling]``."""
        return np.clip(self.raw(x), 0.0, self.ceiling)


def save_regressors(path: Path, regressors: dict[str, RBFRegressor], geometry: str) -> None:
    """Write ``regressors`` (keyed ``"<direction>/<mode>"``) and the feature ``geometry`` to one ``.npz``."""
    arrays: dict[str, np.ndarray] = {"format": np.array(REGRESSORS_FORMAT), "geometry": np.array(geometry),
                                     "keys": np.array(sorted(regressors))}
    for k, key in enumerate(sorted(regressors)):
        for f in fields(RBFRegressor):
            arrays[f"r{k}_{f.name}"] = np.asarray(getattr(regressors[key], f.name))
    np.savez_compressed(path, **arrays)


def load_regressors(path: Path) -> tuple[dict[str, RBFRegressor], str]:
    """The regressors and feature geometry :func:`save_regressors` wrote (``ValueError`` on another format)."""
    with np.load(path, allow_pickle=False) as data:
        if str(data["format"]) != REGRESSORS_FORMAT:
            raise ValueError(f"{path}: not a {REGRESSORS_FORMAT} file (format {data['format']})")
        out = {}
        for k, key in enumerate(data["keys"].tolist()):
            values = {f.name: data[f"r{k}_{f.name}"] for f in fields(RBFRegressor)}
            out[str(key)] = RBFRegressor(
                values["support_vectors"].reshape(-1, len(values["x_lo"])), values["dual_coef"].ravel(),
                float(values["intercept"]), float(values["gamma"]), values["x_lo"], values["x_span"],
                float(values["y_lo"]), float(values["y_span"]), float(values["ceiling"]),
                tuple(int(c) for c in values["columns"].ravel()), bool(values["log_features"]))
        return out, str(data["geometry"])
