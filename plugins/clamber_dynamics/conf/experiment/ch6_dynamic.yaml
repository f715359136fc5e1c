# @package _global_
# Ch. VI §6.7: PFS with learned centroidal dynamics — the feasibility classifier as a checker, the
# Eq. 6.6 edge cost (w_xy = 1, w_s = 3, w_dyn = 0.1) with d_dyn from the regressor, CoM states
# propagated by the regressor, ANA* with epsilon = 0.1, the Eq. 6.7 heuristic with the same weights,
# 30 s, then the whole-sequence dynamics optimization of the anytime solutions, latest first.
# Compare with experiment=ch6_quasistatic_baseline.
# Usage: clamber plan experiment=ch6_dynamic env=rubble_field
defaults:
  - override /planner: pfs_dynamic
  - override /search: ana_star
  - override /heuristic: dijkstra_grid
  - override /edge_cost: [dynamics]
  - override /feasibility: [quasistatic, dynamics]
search: {epsilon: 0.1}
edge_cost:
  dynamics: {w_xy: 1.0, w_step: 3.0, w_dyn: 0.1}
heuristic: {w_xy: 1.0, w_step: 3.0}
feasibility:
  quasistatic: {balance: false}
time_limit: 30.0
bench:
  scenes: [wide_gap, steep_slope, slope_25, rubble_field, rubble_corridor]
  seeds: 5
