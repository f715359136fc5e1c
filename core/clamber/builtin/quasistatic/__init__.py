"""Quasi-static feasibility of contact transitions (Ch. III §3.3).

One checker, ``quasistatic`` (:mod:`.checker`), running its four tests cheapest
first: the footprint lies on its surface, the loose reach bounds hold, the
end-effector link is free of collision with every other surface (python-fcl),
and the support admits static balance (contact wrench cone) at the two critical
configurations of the transition.
"""
