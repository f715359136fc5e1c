"""Capturability model ``learned``: the four Fig. 7.3 classifiers behind :class:`CapturabilityModel` (§7.6).

A batch of capture queries is encoded in the standing-foot frames
(:mod:`clamber_capturability.features`), its rows grouped by capture option,
and each option present is **one** forward pass of its network (so one
expansion's zero-step, foot and palm options and all its swing samples cost at
most four network calls). The edge cost hands its rows over already encoded
(:meth:`LearnedCapturability.probability_of_inputs`). The model folder holds
``capture_0.pt`` … ``capture_3.pt`` and ``metadata.json`` (robot, inputs,
data, metrics); the default is the shipped Talos models, ``models/talos/`` in
this package.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from clamber.errors import ModelFileError
from clamber.interfaces.base import PlanningContext, StrategyConfig
from clamber.interfaces.capturability_model import CaptureOption, CapturabilityModel, CaptureQueries
from clamber.interfaces.options import option

from clamber_capturability.features import encode
from clamber_capturability.networks import CaptureNetwork, load_network, network_file

#: where the shipped models of each robot live
MODELS_ROOT = Path(__file__).resolve().parent / "models"
METADATA = "metadata.json"


def default_models(robot: str) -> Path:
    """The shipped model folder of ``robot`` (``models/<robot>/``)."""
    return MODELS_ROOT / robot


@lru_cache(maxsize=8)
def load_models(folder: str, robot: str) -> dict[CaptureOption, CaptureNetwork]:
    """The four networks of ``folder`` (cached per folder and robot); :class:`ModelFileError` when one is
    missing or unreadable, or the folder's metadata names another robot."""
    path = Path(folder)
    metadata_file = path / METADATA
    if not metadata_file.is_file():
        raise ModelFileError(f"capturability models {path}: no {METADATA} (run `clamber train capturability`)")
    try:
        metadata = json.loads(metadata_file.read_text())
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"capturability models {metadata_file}: not valid JSON ({exc.msg})") from exc
    if metadata.get("robot") != robot:
        raise ModelFileError(f"capturability models {path}: made for robot {metadata.get('robot')!r}, not {robot!r}")
    networks = {}
    for capture in CaptureOption:
        file = network_file(path, capture)
        if not file.is_file():
            raise ModelFileError(f"capturability models {path}: {file.name} missing")
        try:
            networks[capture] = load_network(file, capture)
        except (RuntimeError, ValueError, KeyError) as exc:
            raise ModelFileError(f"capturability model {file}: {str(exc).splitlines()[0]}") from exc
    return networks


@dataclass
class LearnedCapturabilityConfig(StrategyConfig):
    """Options of capturability model ``learned``.

    Attributes
    ----------
    models
        Folder of ``capture_0.pt`` … ``capture_3.pt`` and ``metadata.json``; empty: the shipped
        models of the robot (``models/talos/`` for Talos).
    threshold
        A query is called capturable (:meth:`LearnedCapturability.capturable`) when its
        probability is at least this (0.5 in §7.6).
    """

    name: str = "learned"
    models: str = ""
    threshold: float = option(0.5, ge=0, le=1)


class LearnedCapturability(CapturabilityModel):
    """P(capturable) of capture queries from the four Fig. 7.3 networks, one forward pass per option present."""

    Config = LearnedCapturabilityConfig

    def __init__(self, config: LearnedCapturabilityConfig, context: PlanningContext) -> None:
        super().__init__(config, context)
        import torch

        torch.set_num_threads(1)        # small batches: more threads only add contention on 2 cores
        folder = Path(config.models) if config.models else default_models(context.robot.name)
        self.folder = folder
        self.networks = load_models(str(folder.resolve()), context.robot.name)
        self.calls = 0                  #: network forward passes so far

    def probability(self, queries: CaptureQueries) -> np.ndarray:
        """``(n,)`` P(capturable) of each query (§7.6); rows grouped per option, one forward pass each."""
        return self.probability_of_inputs(encode(queries), len(queries.standing))

    def probability_of_inputs(self, inputs: dict[CaptureOption, tuple[np.ndarray, np.ndarray]],
                              count: int) -> np.ndarray:
        """``(count,)`` P(capturable) of queries already encoded (:func:`~clamber_capturability.features.encode`
        or :func:`~clamber_capturability.features.encode_states`): one forward pass per option present."""
        out = np.zeros(count)
        for capture, (rows, x) in inputs.items():
            out[rows] = self.networks[capture].probability(x)
            self.calls += 1
        return out

    def capturable(self, queries: CaptureQueries) -> np.ndarray:
        """``(n,)`` bool: probability ≥ ``threshold``."""
        config: Any = self.config
        return self.probability(queries) >= config.threshold


__all__ = ["LearnedCapturability", "LearnedCapturabilityConfig", "default_models", "load_models"]
