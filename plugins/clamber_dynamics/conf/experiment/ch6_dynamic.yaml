# @package _global_
# Ch. VI §6.7: PFS with learned centroidal dynamics — the feasibility classifier as a checker, the
# Eq. 6.6 edge cost (w_xy = 1, w_s = 3, w_dyn = 0.1) with d_dyn from the regressor, CoM states
# propagated by the regressor, ANA* with epsilon = 0.1, the Eq. 6.7 heuristic with the same weights,
# 30 s, then the whole-sequence dynamics optimization of the anytime solutions, latest first.
# Compare with experiment=ch6_quasistatic_baseline.
# Usage: clamber plan experiment=ch6_dynamic env=rubble_field
# Strategy options live in each group's own preset (conf/<group>/*.yaml), so that swapping one strategy
# (heuristic=euclidean, edge_cost=[distance], ...) drops that strategy's options with it.
defaults:
  - override /planner: pfs_dynamic
  - override /search: ana_star_ch6
  - override /heuristic: dijkstra_grid_ch6
  - override /edge_cost: [dynamics_ch6]
  - override /feasibility: [quasistatic_no_balance, dynamics]
time_limit: 30.0
bench:
  scenes: [wide_gap, steep_slope, slope_25, rubble_field, rubble_corridor]
  seeds: 5
