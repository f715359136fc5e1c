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

    def __init__(self, inputs: int, outputs: int, dropout: float = 0.0, relu_first: bool = False,
                 device: str | None = None) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = inputs
        for hidden in HIDDEN:
            layers += [nn.Linear(width, hidden, device=device), nn.ReLU()]
            if dropout > 0.0:
                layers.append(nn.Dropout(dropout))
            width = hidden
        layers.append(nn.Linear(width, outputs, device=device))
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


class _FusedLayers:
    """One category's classifier and regressor laid out for :class:`FusedNetworks` (float32, ``inputs × outputs``)."""

    def __init__(self, model: CategoryModel) -> None:
        classifier = [m for m in model.classifier.body if isinstance(m, nn.Linear)]
        regressor = [m for m in model.regressor.body if isinstance(m, nn.Linear)]
        if len(classifier) != len(HIDDEN) + 1 or len(regressor) != len(HIDDEN) + 1:
            raise ValueError(f"category {model.category}: expected {len(HIDDEN) + 1} linear layers per network")
        outputs = regressor[-1].out_features

        # laid out with numpy (the same float32 values; torch's CPU copies are slower at this, once per model)
        def weight(layer: nn.Linear, columns: int = 0) -> np.ndarray:
            w = layer.weight.detach().numpy().astype(np.float32, copy=False).T
            return np.pad(w, ((0, 0), (0, columns - w.shape[1]))) if columns else w

        def bias(layer: nn.Linear, columns: int = 0) -> np.ndarray:
            b = layer.bias.detach().numpy().astype(np.float32, copy=False)
            return np.pad(b, (0, columns - len(b))) if columns else b

        def tensor(a: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(np.ascontiguousarray(a))

        self.inputs = DIMENSIONS[model.category]
        self.width = HIDDEN[0]
        self.w_in = tensor(np.concatenate([weight(classifier[0]), weight(regressor[0])], axis=1))
        self.b_in = tensor(np.concatenate([bias(classifier[0]), bias(regressor[0])]))
        self.hidden = [(tensor(np.stack([weight(c), weight(r)])), tensor(np.stack([bias(c), bias(r)])[:, None, :]))
                       for c, r in zip(classifier[1:-1], regressor[1:-1])]
        self.w_out = tensor(np.stack([weight(classifier[-1], outputs), weight(regressor[-1])]))
        self.b_out = tensor(np.stack([bias(classifier[-1], outputs), bias(regressor[-1])])[:, None, :])

    def forward(self, z: np.ndarray) -> torch.Tensor:
        """(2 × n × 7): the classifier's logit (column 0 of ``[0]``) and the regressor's raw outputs (``[1]``)."""
        n = len(z)     # (the bias added after each product: cheaper than torch's broadcast into addmm/baddbmm)
        h = torch.mm(torch.from_numpy(z), self.w_in).add_(self.b_in).relu_().view(n, 2, self.width).transpose(0, 1)
        for w, b in self.hidden:
            h = torch.bmm(h, w).add_(b).relu_()
        return torch.bmm(h, self.w_out).add_(self.b_out)


class FusedNetworks:
    """The networks of every category, run as one float32 forward pass per category (the MLP of Fig. 6.5).

    The planner asks, per expansion, for some 60–80 rows spread over two or
    three categories. For batches that small, calling the two :class:`Mlp`
    modules of each :class:`CategoryModel` costs about as much in per-call
    overhead (module dispatch, eight ``linear`` calls on transposed weights,
    the output concatenation, the normalisation and conversions per call) as
    in arithmetic. Here the weights are laid out once, as contiguous float32
    ``inputs × outputs`` matrices, and per category present the classifier
    and the regressor run side by side:

    * layer 1: one matrix product with both first layers side by side
      (``dim × 512``), since both networks read the same normalised inputs;
    * layers 2 and 3: one batched product each over the pair (``2 × 256 × 256``);
    * output layer: one batched product (``2 × 256 × 7``, the classifier's
      single logit padded with zero columns),

    each followed by its bias (and a ReLU but for the output layer). The
    input normalisation, the classifier's sigmoid, the objective's ReLU and the
    output de-normalisation are done once for the whole batch, with each row's
    category's statistics. Per expansion that is 4 matrix products per category
    present instead of the modules' 8 linear layers, and no per-call
    conversions. The products stay torch's (MKL, single-threaded by default):
    on this work they are faster than numpy's, whose OpenBLAS threads also
    contend with torch's when both run in one process.

    The operations are those of :meth:`CategoryModel.predict` (the modules in
    evaluation mode): the same float32 inputs, normalised with the same
    float32 operations, the same weights, biases and non-linearities, so the
    results agree with it up to float32 rounding — the matrix products may
    sum in another order, which the inputs far outside the training
    distribution (a feature whose training spread was nil has a standard
    deviation of 10⁻⁶) can amplify. torch's intra-op thread setting applies
    (see :class:`~clamber_dynamics.model.LearnedDynamics`).

    Parameters
    ----------
    models
        The loaded (or trained) category models, by category; their modules are left as they are.
    """

    def __init__(self, models: dict[int, CategoryModel]) -> None:
        self.layers = {c: _FusedLayers(model) for c, model in models.items()}
        top, width = max(models), max(DIMENSIONS[c] for c in models)
        self.x_mean = np.zeros((top + 1, width), dtype=np.float32)   # padding columns: mean 0, std 1
        self.x_std = np.ones((top + 1, width), dtype=np.float32)
        self.y_mean = np.zeros((top + 1, 7), dtype=np.float32)
        self.y_std = np.ones((top + 1, 7), dtype=np.float32)
        for c, model in models.items():
            self.x_mean[c, :DIMENSIONS[c]] = model.x_mean.numpy()
            self.x_std[c, :DIMENSIONS[c]] = model.x_std.numpy()
            self.y_mean[c] = model.y_mean.numpy()
            self.y_std[c] = model.y_std.numpy()

    def predict(self, inputs: np.ndarray, categories: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Feasibility probability (n,) and the 7 outputs (n×7), float32, of rows of several categories.

        Parameters
        ----------
        inputs
            (n × w) raw inputs; row ``i`` is ``inputs[i, :DIMENSIONS[categories[i]]]`` (zero padded to ``w``).
        categories
            (n,) each row's category.

        Returns
        -------
        probability, outputs
            What :meth:`CategoryModel.predict` of each row's category returns for it, to float32 rounding.
        """
        n = len(categories)
        if n == 0:
            return np.zeros(0, dtype=np.float32), np.zeros((0, 7), dtype=np.float32)
        order = np.argsort(categories, kind="stable")
        ordered = categories[order]
        cuts = np.flatnonzero(ordered[1:] != ordered[:-1]) + 1
        starts, ends = [0, *cuts.tolist()], [*cuts.tolist(), n]
        w = inputs.shape[1]
        z = (inputs[order].astype(np.float32) - self.x_mean[ordered, :w]) / self.x_std[ordered, :w]
        raw = [self.layers[int(ordered[a])].forward(z[a:b, :self.layers[int(ordered[a])].inputs])
               for a, b in zip(starts, ends)]
        out = torch.cat(raw, dim=1) if len(raw) > 1 else raw[0]
        probability = np.empty(n, dtype=np.float32)
        probability[order] = torch.sigmoid(out[0, :, 0]).numpy()
        y = out[1].numpy()
        np.maximum(y[:, 0], 0.0, out=y[:, 0])          # the objective's ReLU (Mlp.forward, evaluation mode)
        outputs = np.empty((n, 7), dtype=np.float32)
        outputs[order] = y * self.y_std[ordered] + self.y_mean[ordered]
        return probability, outputs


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


def _float32(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A stored state dict as float32 tensors."""
    return {k: torch.from_numpy(v.numpy().astype(np.float32)) for k, v in state.items()}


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
        # modules without storage ("meta"), given the stored weights: no random initialisation to overwrite,
        # and float16 → float32 by numpy (exact; torch's CPU conversion is several times slower)
        classifier = Mlp(DIMENSIONS[category], 1, dropout, device="meta")
        regressor = Mlp(DIMENSIONS[category], 7, relu_first=True, device="meta")
        classifier.load_state_dict(_float32(payload["classifier"]), assign=True)
        regressor.load_state_dict(_float32(payload["regressor"]), assign=True)
        return CategoryModel(category, classifier, regressor, payload["x_mean"].numpy(), payload["x_std"].numpy(),
                             payload["y_mean"].numpy(), payload["y_std"].numpy())
    except (KeyError, RuntimeError, AttributeError) as exc:
        raise _fail(path, f"weights do not fit the network ({type(exc).__name__})") from None


def load_models(directory: str | Path, robot: str) -> dict[int, CategoryModel]:
    """Every category's model from ``directory`` (checked against ``robot``)."""
    directory = Path(directory)
    metadata = read_metadata(directory, robot)
    return {c: load_category(directory, c, robot, metadata) for c in CATEGORIES}
