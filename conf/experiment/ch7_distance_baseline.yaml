# @package _global_
# Ch. VII §7.8: the baseline footstep planner that considers only moving distance and steps
# (w_cap = 0, w_s = 3, 1 minute), on the narrow strip, rubble with a wall and the oil platform.
defaults:
  - override /search: ana_star
  - override /heuristic: dijkstra_grid
  - override /edge_cost: [distance]
search: {epsilon: 0.1}
edge_cost:
  distance: {w_theta: 0.0, w_step: 3.0}
heuristic: {w_step: 3.0}
transition: {palms: true}
time_limit: 60.0
bench:
  scenes: [narrow_flat, rubble_with_wall, oil_platform]
  seeds: 5
