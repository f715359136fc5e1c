"""Comparing two revisions' plan documents for benchmarks/bench_search.py (issue 10: the same verdicts).

Two plans are the same when they visit the same stances — the same end effectors on the same surfaces at
the same poses, ``q`` and ``−q`` being one rotation — and cost the same; with the search order unchanged,
a faster planner must return exactly the baseline's plan (SPEC §2 for the plan document).
"""
from __future__ import annotations

from typing import Any

PLAN_TOLERANCE = 1e-9  # positions (m) and quaternion components; beyond it two plans differ


def _contacts(stance: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return stance.get("contacts", stance)


def plan_difference(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> tuple[str, float]:
    """Compare two plans' stances: ``("identical"|"equal"|"different", max |Δ|)`` with a reason.

    Positions and quaternions are compared component-wise; ``q`` and ``−q`` are the same rotation.
    ``equal`` means within :data:`PLAN_TOLERANCE` but not bit-identical; ``different`` carries the
    first structural difference or the largest numeric one in the returned text.
    """
    if a == b:
        return "identical", 0.0
    if len(a) != len(b):
        return f"different: {len(a)} vs {len(b)} stances", float("inf")
    worst = 0.0
    for i, (sa, sb) in enumerate(zip(a, b)):
        ca, cb = _contacts(sa), _contacts(sb)
        if sorted(ca) != sorted(cb):
            return f"different: stance {i} has {sorted(ca)} vs {sorted(cb)}", float("inf")
        for ee in ca:
            if ca[ee]["surface"] != cb[ee]["surface"]:
                return (f"different: stance {i} {ee} on surface {ca[ee]['surface']} vs {cb[ee]['surface']}",
                        float("inf"))
            dp = max(abs(x - y) for x, y in zip(ca[ee]["position"], cb[ee]["position"]))
            qa, qb = ca[ee]["quaternion"], cb[ee]["quaternion"]
            dq = min(max(abs(x - y) for x, y in zip(qa, qb)), max(abs(x + y) for x, y in zip(qa, qb)))
            worst = max(worst, dp, dq)
    if worst <= PLAN_TOLERANCE:
        return "equal", worst
    return f"different: max |Δ| {worst:.3g} in the contact poses", worst


def same_cost(a: float | None, b: float | None) -> bool:
    if a is None or b is None:
        return a is b
    return abs(a - b) <= 1e-9 * max(1.0, abs(a))


def describe(kind: str, da: dict[str, Any], db: dict[str, Any]) -> str:
    """One verdict line for the two revisions' (first or final) plans ``da`` (baseline), ``db``."""
    if da["status"] != db["status"]:
        return f"{kind}: status {da['status']} vs {db['status']}"
    if da["status"] != "success":
        return f"{kind}: both {da['status']}"
    verdict, worst = plan_difference(da["stances"], db["stances"])
    ca, cb = plan_cost(da), plan_cost(db)
    cost = f"cost {ca:.6f}" if same_cost(ca, cb) else f"cost {ca:.6f} vs {cb:.6f}"
    if verdict in ("identical", "equal") and same_cost(ca, cb):
        within = f" to {worst:.0e}" if verdict == "equal" else ""  # a different rounding, not another plan
        return f"{kind}: same plan ({verdict}{within}, {len(da['stances'])} stances, {cost})"
    return f"{kind}: {verdict}; {cost}"


def plan_cost(document: dict[str, Any]) -> float | None:
    return document["solutions"][-1]["cost"] if document.get("solutions") else None


def costs(document: dict[str, Any]) -> list[float]:
    return [s["cost"] for s in document.get("solutions", [])]


def is_prefix(short: list[float], long: list[float]) -> bool:
    return len(short) <= len(long) and all(same_cost(a, b) for a, b in zip(short, long))
