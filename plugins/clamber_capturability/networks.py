"""The capturability classifier of Fig. 7.3 (right): 3 × 256 ReLU, dropout 0.1, sigmoid output.

One network per capture option. The z-scoring of the inputs (§7.6: "inputs
z-scored") is part of the module (buffers ``mean``, ``std``), so a saved
network is self-contained: :func:`save_network` writes one small ``.pt`` of
tensors (``torch.load(weights_only=True)`` reads it back).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from clamber_capturability.features import DIMENSIONS
from clamber.interfaces.capturability_model import CaptureOption

#: hidden layers and width of Fig. 7.3
HIDDEN_LAYERS = 3
WIDTH = 256
DROPOUT = 0.1


class CaptureNetwork(nn.Module):
    """P(capturable) from one option's Fig. 7.3 inputs (returns the logit; :meth:`probability` the sigmoid)."""

    def __init__(self, inputs: int, mean: np.ndarray | None = None, std: np.ndarray | None = None) -> None:
        super().__init__()
        self.inputs = inputs
        self.register_buffer("mean", torch.as_tensor(np.zeros(inputs) if mean is None else mean,
                                                     dtype=torch.float32))
        self.register_buffer("std", torch.as_tensor(np.ones(inputs) if std is None else std, dtype=torch.float32))
        layers: list[nn.Module] = []
        width = inputs
        for _ in range(HIDDEN_LAYERS):
            layers += [nn.Linear(width, WIDTH), nn.ReLU(), nn.Dropout(DROPOUT)]
            width = WIDTH
        layers.append(nn.Linear(width, 1))
        self.body = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body((x - self.mean) / self.std).squeeze(-1)

    @torch.no_grad()
    def probability(self, x: np.ndarray) -> np.ndarray:
        """``(m,)`` sigmoid outputs for ``(m, inputs)`` rows, as in evaluation mode (no dropout).

        The inference path: the layers' weights applied directly (``linear``, in-place ReLU), the same
        arithmetic as :meth:`forward` in evaluation mode without the modules' call overhead.
        """
        if not len(x):
            return np.zeros(0)
        h = (torch.as_tensor(x, dtype=torch.float32) - self.mean) / self.std
        layers = [m for m in self.body if isinstance(m, nn.Linear)]
        for layer in layers[:-1]:
            h = F.linear(h, layer.weight, layer.bias).relu_()
        h = F.linear(h, layers[-1].weight, layers[-1].bias)
        return torch.sigmoid(h.squeeze(-1)).numpy().astype(np.float64)


def network_file(folder: Path, option: CaptureOption) -> Path:
    """``folder/capture_<option>.pt`` (``capture_0.pt`` … ``capture_3.pt``)."""
    return Path(folder) / f"capture_{int(option)}.pt"


def save_network(network: CaptureNetwork, path: Path) -> None:
    """Write ``network``'s tensors (weights and z-scoring) to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"inputs": torch.tensor(network.inputs), **network.state_dict()}, path)


def load_network(path: Path, option: CaptureOption) -> CaptureNetwork:
    """The network saved at ``path`` for ``option``; ``ValueError`` when its input size is not Fig. 7.3's."""
    state = torch.load(path, map_location="cpu", weights_only=True)
    inputs = int(state.pop("inputs"))
    if inputs != DIMENSIONS[option]:
        raise ValueError(f"{path}: {inputs} inputs, option {option.name} takes {DIMENSIONS[option]}")
    network = CaptureNetwork(inputs)
    network.load_state_dict(state)
    network.eval()
    return network


__all__ = ["CaptureNetwork", "DROPOUT", "HIDDEN_LAYERS", "WIDTH", "load_network", "network_file", "save_network"]
