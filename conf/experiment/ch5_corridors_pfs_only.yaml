# @package _global_
# Ch. V §5.11: the "PFS Only" baseline of Table 5.1 on the two-corridor and two-staircase worlds
# (w_s = 3; the dissertation used 50 environments and 500 s; here 10 seeds and 120 s).
defaults:
  - override /search: ana_star
  - override /heuristic: dijkstra_grid
  - override /edge_cost: [distance]
edge_cost:
  distance: {w_step: 3.0}
heuristic: {w_step: 3.0, resolution: 0.15, heading_bins: 12}
time_limit: 120.0
bench:
  scenes: [two_corridor, two_staircase]
  seeds: 10
