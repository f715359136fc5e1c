# @package _global_
# Ch. VII §7.8: the baseline footstep planner that considers only moving distance and steps
# (w_cap = 0, w_s = 3, 1 minute), on the narrow strip, rubble with a wall and the oil platform; the
# transition model plans palm contacts (its default, palms: true).
# Strategy options live in each group's own preset (conf/<group>/*.yaml), so that swapping one strategy
# (heuristic=euclidean, edge_cost=[distance], ...) drops that strategy's options with it.
defaults:
  - override /search: ana_star_ch6
  - override /heuristic: dijkstra_grid_ch6
  - override /edge_cost: [distance_ch6]
time_limit: 60.0
bench:
  scenes: [narrow_flat, rubble_with_wall, oil_platform]
  seeds: 5
