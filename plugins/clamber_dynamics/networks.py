"""The networks of Fig. 6.5 and their model files.

Per category (Fig. 6.4), two networks with the same hidden layers — three
fully connected layers of 256 ReLU units:

* a feasibility classifier, one logit (a two-class softmax is a logistic
  regressor, §6.6), feasible when ``sigmoid ≥ 0.5``;
* a regressor with 7 outputs: the objective through a ReLU (so it is never
  negative, §6.6) and the final CoM position and velocity, linear. The loss
  is taken on the ReLU's input (the targets are ≥ 0, so the optimum is the
  same): a ReLU output trained through itself dies on heavy-tailed targets —
  once negative for every sample its gradient is zero for good.

Inputs are standardised with the training set's mean and standard deviation
(as the original planner's ``input_mean_std`` files); regression targets
likewise (the objective only scaled, so that the ReLU keeps it ≥ 0).

Model files (``<dir>/``): ``category_<c>.pt`` (a ``torch.save`` dict of
tensors and plain values: weights stored as float16 to keep the shipped
models small, normalisation, format, robot, category), ``metadata.json``
(format, robot, categories, dataset hash, training settings, sha256 of each
``.pt``) and ``metrics.json``. :func:`load_category` raises
:class:`~clamber.errors.ModelFileError` (one line, exit status 2) for a
missing, truncated or corrupt file, or one for another robot, category or
format version.
"""
from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from clamber.errors import ModelFileError

from clamber_dynamics.categories import CATEGORIES, DIMENSIONS

MODEL_FORMAT = "clamber.dynamics-model/1"
HIDDEN = (256, 256, 256)


class Mlp(nn.Module):
    """Three hidden ReLU layers of 256 (Fig. 6.5); ``relu_first`` puts a ReLU on output 0 (the objective)."""

    def __init__(self, inputs: int, outputs: int, dropout: float = 0.0, relu_first: bool = False) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = inputs
        for hidden in HIDDEN:
            layers += [nn.Linear(width, hidden), nn.ReLU()]
            if dropout > 0.0:
                layers.append(nn.Dropout(dropout))
            width = hidden
        layers.append(nn.Linear(width, outputs))
        self.body = nn.Sequential(*layers)
        self.relu_first = relu_first

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Outputs; in training mode the objective's ReLU is skipped (the loss is on its input)."""
        y = self.body(x)
        if self.relu_first and not self.training:
            y = torch.cat([torch.relu(y[:, :1]), y[:, 1:]], dim=1)
        return y


class CategoryModel:
    """Classifier + regressor of one category with their normalisation (inference, float32)."""

    def __init__(self, category: int, classifier: Mlp, regressor: Mlp, x_mean: np.ndarray, x_std: np.ndarray,
                 y_mean: np.ndarray, y_std: np.ndarray) -> None:
        self.category = category
        self.classifier = classifier.eval()
        self.regressor = regressor.eval()
        self.x_mean = torch.as_tensor(x_mean, dtype=torch.float32)
        self.x_std = torch.as_tensor(x_std, dtype=torch.float32)
        self.y_mean = torch.as_tensor(y_mean, dtype=torch.float32)
        self.y_std = torch.as_tensor(y_std, dtype=torch.float32)

    def predict(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Feasibility probability (n,) and the 7 outputs (n×7) for raw inputs (n×dim)."""
        with torch.inference_mode():
            z = (torch.as_tensor(np.asarray(x, dtype=np.float32)) - self.x_mean) / self.x_std
            p = torch.sigmoid(self.classifier(z)[:, 0])
            y = self.regressor(z) * self.y_std + self.y_mean
        return p.numpy().astype(float), y.numpy().astype(float)


def output_normalisation(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Target mean/std; the objective is only scaled (mean 0, so the ReLU output stays ≥ 0).

    The objective is heavy-tailed (its 99th percentile is tens of times its
    median), so it is scaled by its mean absolute value, not its standard
    deviation, which would squash most targets near 0 where the ReLU dies.
    """
    mean = y.mean(axis=0)
    std = np.maximum(y.std(axis=0), 1e-6)
    mean[0] = 0.0
    std[0] = max(float(np.mean(np.abs(y[:, 0]))), 1e-6)
    return mean, std


def _half(module: nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().to(torch.float16) for k, v in module.state_dict().items()}


def round_to_stored(module: nn.Module) -> None:
    """Round the weights to what is stored (float16), so metrics describe the shipped model."""
    with torch.no_grad():
        for p in module.parameters():
            p.copy_(p.to(torch.float16).to(torch.float32))


def save_category(path: Path, model: CategoryModel, robot: str, dropout: float) -> str:
    """Write ``category_<c>.pt``; returns its sha256."""
    payload = {
        "format": MODEL_FORMAT, "robot": robot, "category": model.category, "inputs": DIMENSIONS[model.category],
        "hidden": list(HIDDEN), "dropout": dropout,
        "classifier": _half(model.classifier), "regressor": _half(model.regressor),
        "x_mean": model.x_mean.clone(), "x_std": model.x_std.clone(),
        "y_mean": model.y_mean.clone(), "y_std": model.y_std.clone(),
    }
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    data = buffer.getvalue()
    path.write_bytes(data)
    return hashlib.sha256(data).hexdigest()


def _fail(path: Path, why: str) -> ModelFileError:
    return ModelFileError(f"dynamics model {path}: {why}")


def read_metadata(directory: Path, robot: str | None = None) -> dict[str, Any]:
    path = directory / "metadata.json"
    if not path.is_file():
        raise _fail(path, "missing (train one with `clamber train dynamics`)")
    try:
        meta = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise _fail(path, f"unreadable ({type(exc).__name__})") from None
    if not isinstance(meta, dict) or meta.get("format") != MODEL_FORMAT:
        raise _fail(path, f"format {meta.get('format') if isinstance(meta, dict) else None!r}, "
                          f"expected {MODEL_FORMAT!r}")
    if robot is not None and meta.get("robot") != robot:
        raise _fail(path, f"trained for robot {meta.get('robot')!r}, not {robot!r}")
    return meta


def load_category(directory: Path, category: int, robot: str, metadata: dict[str, Any] | None = None) -> CategoryModel:
    """Load and check one category's networks (see the module docstring for the errors)."""
    metadata = metadata if metadata is not None else read_metadata(directory, robot)
    path = directory / f"category_{category}.pt"
    if not path.is_file():
        raise _fail(path, "missing")
    data = path.read_bytes()
    expected = (metadata.get("files") or {}).get(path.name)
    if expected is not None and hashlib.sha256(data).hexdigest() != expected:
        raise _fail(path, "corrupt or truncated (sha256 differs from metadata.json)")
    try:
        payload = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for truncated/corrupt archives
        raise _fail(path, f"corrupt or truncated ({type(exc).__name__})") from None
    if not isinstance(payload, dict) or payload.get("format") != MODEL_FORMAT:
        raise _fail(path, f"format {payload.get('format') if isinstance(payload, dict) else None!r}, "
                          f"expected {MODEL_FORMAT!r}")
    if payload.get("robot") != robot:
        raise _fail(path, f"trained for robot {payload.get('robot')!r}, not {robot!r}")
    if payload.get("category") != category or payload.get("inputs") != DIMENSIONS[category]:
        raise _fail(path, f"holds category {payload.get('category')!r}, expected {category}")
    try:
        dropout = float(payload.get("dropout", 0.0))
        classifier = Mlp(DIMENSIONS[category], 1, dropout)
        regressor = Mlp(DIMENSIONS[category], 7, relu_first=True)
        classifier.load_state_dict({k: v.float() for k, v in payload["classifier"].items()})
        regressor.load_state_dict({k: v.float() for k, v in payload["regressor"].items()})
        return CategoryModel(category, classifier, regressor, payload["x_mean"].numpy(), payload["x_std"].numpy(),
                             payload["y_mean"].numpy(), payload["y_std"].numpy())
    except (KeyError, RuntimeError, AttributeError) as exc:
        raise _fail(path, f"weights do not fit the network ({type(exc).__name__})") from None


def load_models(directory: str | Path, robot: str) -> dict[int, CategoryModel]:
    """Every category's model from ``directory`` (checked against ``robot``)."""
    directory = Path(directory)
    metadata = read_metadata(directory, robot)
    return {c: load_category(directory, c, robot, metadata) for c in CATEGORIES}
