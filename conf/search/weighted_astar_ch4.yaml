# Weighted A* (f = g + 4 h) for the random-surface family of Ch. IV §4.6.1 (experiment=ch4_random_surfaces).
# ANA*'s first phase (G = inf) is greedy on h alone; on these scenes it sinks into basins of equal h that never
# end (the same feet re-placed at new headings and millimetre shifts are new states), while weighted A* pays
# w_s = 10 in g for each such step and leaves the basin. Usage: search=weighted_astar_ch4
defaults:
  - weighted_astar
  - _self_
weight: 4.0
