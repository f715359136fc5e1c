# @package _global_
# Ch. IV §4.6.1: PFS (the baseline of Fig. 4.5) on random tilted-quadrilateral environments.
# The issue's target: >= 90 % success on 20 seeds within 60 s (the dissertation: 35 % within 300 s).
# The distance cost's defaults are the §4.6 parameters (w_theta = 0.3, w_step = 10).
# The foothold-graph heuristic sees where a foot can stand (footprint inside a surface, link box clear,
# one foot able to balance there) and which stances cannot lift a foot; weighted A* (w = 4) leaves the
# basins of equal h that stall ANA*'s greedy first phase (conf/search/weighted_astar_ch4.yaml).
# Strategy options live in each group's own preset (conf/<group>/*.yaml), so that swapping one strategy
# (heuristic=euclidean, edge_cost=[distance], ...) drops that strategy's options with it.
defaults:
  - override /search: weighted_astar_ch4
  - override /heuristic: foothold_grid
  - override /edge_cost: [distance]
  - override /feasibility: [quasistatic]
time_limit: 60.0
bench:
  scenes: [random_surfaces]
  seeds: 20
