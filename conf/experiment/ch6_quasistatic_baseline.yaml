# @package _global_
# Ch. VI §6.7: the quasi-static contact planner the dynamics-aware planner is compared with
# (Eq. 6.6 without d_dyn: w_xy = 1, w_s = 3; Eq. 6.7 heuristic; ANA* with epsilon = 0.1; 30 s).
# It fails the 30-degree slope (no static balance at mu = 0.5); it fails the 0.5 m gap with the default
# step set (strides up to 0.4 m), not with the large-step model of ch6_quasistatic_wide_gap.
defaults:
  - override /search: ana_star
  - override /heuristic: dijkstra_grid
  - override /edge_cost: [distance]
search: {epsilon: 0.1}
edge_cost:
  distance: {w_theta: 0.0, w_step: 3.0}
heuristic: {w_xy: 1.0, w_step: 3.0}
time_limit: 30.0
bench:
  scenes: [wide_gap, steep_slope, rubble_field, rubble_corridor]
  seeds: 5
