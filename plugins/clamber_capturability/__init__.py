"""clamber_capturability: Chapter VII's learned capturability.

Disturbances of the environment (§7.4, Eq. 7.2), zero- and one-step capture
labels from the core's centroidal optimiser (§7.3, §7.5), the four
classifiers of Fig. 7.3, the disturbance-robust edge cost of Eq. 7.3 with
both estimators (Eqs. 7.4–7.5) and the Monte-Carlo evaluation of Fig. 7.7.
"""
from __future__ import annotations

from clamber.hookspecs import hookimpl


@hookimpl
def clamber_config_searchpath():  # type: ignore[no-untyped-def]
    return ["pkg://clamber_capturability.conf"]


@hookimpl
def clamber_capturability_models():  # type: ignore[no-untyped-def]
    from clamber_capturability.model import LearnedCapturability

    return {"learned": LearnedCapturability}
