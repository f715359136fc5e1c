"""Transition costs (SPEC §2): finite, non-negative, the sum of their terms; the plan's cost is their sum.

Check ``cost``.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from clamber.validate.report import ValidationReport

COST_RELATIVE_TOLERANCE = 1e-6
SOLUTION_COST_RELATIVE_TOLERANCE = 1e-4


def check_costs(doc: Mapping[str, Any], raw: list[Mapping[str, Any]], status: str,
                 report: ValidationReport) -> None:
    total_cost = 0.0
    for t, transition in enumerate(raw):
        report.count("cost")
        cost = transition.get("cost")
        if cost is None:
            report.add("cost", "the transition has no cost", transition=t)
            continue
        total = float(cost["total"])
        total_cost += total
        if not math.isfinite(total):
            report.add("cost", f"cost.total {total!r} is not finite", transition=t)
        elif total < 0:
            report.add("cost", f"cost.total {total:g} is negative", transition=t)
        terms = cost.get("terms")
        if terms:
            summed = float(sum(terms.values()))
            if abs(summed - total) > COST_RELATIVE_TOLERANCE * max(1.0, abs(total)):
                report.add("cost", f"cost.total {total:g} differs from the sum of its terms {summed:g}",
                           transition=t)
    solutions = doc.get("solutions") or []
    if status == "success" and solutions and "cost" in solutions[-1]:
        report.count("cost")
        claimed = float(solutions[-1]["cost"])
        if abs(claimed - total_cost) > SOLUTION_COST_RELATIVE_TOLERANCE * max(1.0, abs(total_cost)):
            report.add("cost", f"the last solution's cost {claimed:g} differs from the sum of the "
                               f"transition costs {total_cost:g}")


__all__ = ["check_costs"]
