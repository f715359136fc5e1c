# @package _global_
# Ch. V §5.11: the "PFS Only" baseline of Table 5.1 on the two-corridor and two-staircase worlds
# (w_s = 3; the dissertation used 50 environments and 500 s; here 10 seeds and 120 s).
# Strategy options live in each group's own preset (conf/<group>/*.yaml), so that swapping one strategy
# (heuristic=euclidean, edge_cost=[distance], ...) drops that strategy's options with it.
defaults:
  - override /search: ana_star
  - override /heuristic: dijkstra_grid_ch5
  - override /edge_cost: [distance_ch5]
time_limit: 120.0
bench:
  scenes: [two_corridor, two_staircase]
  seeds: 10
