"""clamber_traversability: Chapter V's learned traversability, guiding torso path and segmentation.

Features of torso windows (Eqs. 5.6–5.7, Alg. 5: :mod:`.features`), the
untrained feature baseline of the ``traversability`` group (``features``), the trained
§5.5 RBF SVRs shipped in ``trained/`` (``svr``: :mod:`.svr_model`),
the guiding path over SE(2) × M (Eqs. 5.3–5.4: :mod:`.guiding_path`) and the
Eq. 5.9 segmenter of the ``segmenter`` group (``eq59``).
"""
from __future__ import annotations

from clamber.hookspecs import hookimpl


@hookimpl
def clamber_config_searchpath():  # type: ignore[no-untyped-def]
    return ["pkg://clamber_traversability.conf"]


@hookimpl
def clamber_traversability_models():  # type: ignore[no-untyped-def]
    from clamber_traversability.models import FeatureTraversability
    from clamber_traversability.svr_model import SVRTraversability

    return {"features": FeatureTraversability, "svr": SVRTraversability}


@hookimpl
def clamber_segmenters():  # type: ignore[no-untyped-def]
    from clamber_traversability.segmenter import Eq59Segmenter

    return {"eq59": Eq59Segmenter}


@hookimpl
def clamber_planners():  # type: ignore[no-untyped-def]
    """``planner=segmented``: guiding path, segments, PFS / RA per segment (Alg. 6, :mod:`.segmented`)."""
    from clamber_traversability.segmented import Segmented

    return {"segmented": Segmented}


@hookimpl
def clamber_datasets():  # type: ignore[no-untyped-def]
    """The ``traversability`` data kind of ``clamber datagen`` / ``clamber train`` (:mod:`.datagen`)."""
    from clamber_traversability.datagen import TRAVERSABILITY_DATA

    return {"traversability": TRAVERSABILITY_DATA}
