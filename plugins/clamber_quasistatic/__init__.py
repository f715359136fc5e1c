"""clamber_quasistatic: quasi-static feasibility of contact transitions (Ch. III §3.3).

One checker, ``quasistatic``, running its four tests cheapest first: the
footprint lies on its surface, the loose reach bounds hold, the end-effector
link is free of collision with every other surface (python-fcl), and the
support admits static balance (contact wrench cone) at the two critical
configurations of the transition.
"""
from __future__ import annotations

from clamber.hookspecs import hookimpl
from clamber_quasistatic.checker import QuasiStatic


@hookimpl
def clamber_feasibility_checkers():  # type: ignore[no-untyped-def]
    return {"quasistatic": QuasiStatic}
