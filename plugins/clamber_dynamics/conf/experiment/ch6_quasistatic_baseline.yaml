# @package _global_
# Ch. VI §6.7: the quasi-static contact planner the dynamics-aware planner is compared with
# (Eq. 6.6 without d_dyn: w_xy = 1, w_s = 3; Eq. 6.7 heuristic; ANA* with epsilon = 0.1; 30 s).
# Static balance is checked twice: the CWC polygon test of the quasistatic checker and whole-body IK
# of the two critical configurations with the CoM in the support's static polygon (kinematics).
# It fails the 30-degree slope (no static balance at mu = 0.5) and the 0.5 m gap (see
# ch6_quasistatic_wide_gap).
# Strategy options live in each group's own preset (conf/<group>/*.yaml), so that swapping one strategy
# (heuristic=euclidean, edge_cost=[distance], ...) drops that strategy's options with it.
defaults:
  - override /search: ana_star_ch6
  - override /heuristic: dijkstra_grid_ch6
  - override /edge_cost: [distance_ch6]
  - override /feasibility: [quasistatic, kinematics]
time_limit: 30.0
bench:
  scenes: [wide_gap, steep_slope, slope_25, rubble_field, rubble_corridor]
  seeds: 5
