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


@hookimpl
def clamber_edge_costs():  # type: ignore[no-untyped-def]
    from clamber_capturability.cost import CapturabilityCost

    return {"capturability": CapturabilityCost}


@hookimpl
def clamber_evaluations():  # type: ignore[no-untyped-def]
    from clamber_capturability import evaluate, experiment

    return {"capturability": evaluate.main, "fig7_7": experiment.main}


@hookimpl
def clamber_plan_finished(document, environment, robot, config):  # type: ignore[no-untyped-def]
    """``stats.capturability`` (c_cap per transition, P_success of Eq. 7.6) when the plan was priced by it."""
    options = (config.get("edge_cost") or {}).get("capturability")
    if options:
        from clamber_capturability.cost import plan_capturability

        document["stats"]["capturability"] = {
            "model": options.get("model"), "estimator": options.get("estimator"),
            **plan_capturability(document, float(options.get("w_cap", 0.0)))}


@hookimpl
def clamber_datasets():  # type: ignore[no-untyped-def]
    from clamber_capturability.datagen import CAPTURABILITY_DATA

    return {"capturability": CAPTURABILITY_DATA}
