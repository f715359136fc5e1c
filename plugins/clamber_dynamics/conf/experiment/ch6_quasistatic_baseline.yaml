# @package _global_
# Ch. VI §6.7: the quasi-static contact planner the dynamics-aware planner is compared with
# (Eq. 6.6 without d_dyn: w_xy = 1, w_s = 3; Eq. 6.7 heuristic; ANA* with epsilon = 0.1; 30 s).
# Static balance is checked twice: the CWC polygon test of the quasistatic checker and whole-body IK
# of the two critical configurations with the CoM in the support's static polygon (kinematics).
# It fails the 30-degree slope (no static balance at mu = 0.5) and the 0.5 m gap (see
# ch6_quasistatic_wide_gap).
defaults:
  - override /search: ana_star
  - override /heuristic: dijkstra_grid
  - override /edge_cost: [distance]
  - override /feasibility: [quasistatic, kinematics]
search: {epsilon: 0.1}
edge_cost:
  distance: {w_theta: 0.0, w_step: 3.0}
heuristic: {w_xy: 1.0, w_step: 3.0}
time_limit: 30.0
bench:
  scenes: [wide_gap, steep_slope, slope_25, rubble_field, rubble_corridor]
  seeds: 5
