"""Deterministic stand-in capturability models for the cost tests (no training, no shipped weights)."""
from __future__ import annotations

import json
from pathlib import Path

import torch

from clamber.interfaces.capturability_model import CaptureOption

from clamber_capturability.features import DIMENSIONS
from clamber_capturability.networks import CaptureNetwork, network_file, save_network


def write_sharp_models(folder: Path, seed: int) -> str:
    """Untrained Fig. 7.3 networks (``seed``) with the output layer scaled ×200, written to ``folder``.

    Their outputs lie far from the 0.5 threshold, so the counts n_c of Eq. 7.4
    do not hinge on the last bits of float32 arithmetic.
    """
    torch.manual_seed(seed)
    for option in CaptureOption:
        network = CaptureNetwork(DIMENSIONS[option])
        with torch.no_grad():
            network.body[-1].weight.mul_(200.0)
        save_network(network, network_file(folder, option))
    (folder / "metadata.json").write_text(json.dumps({"robot": "talos"}))
    return str(folder)
