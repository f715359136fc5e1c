# @package _global_
# Ch. VII §7.7-7.8: the disturbance-robust footstep planner. ANA* (epsilon = 0.1), the Eq. 7.8 grid
# heuristic (w_s = 3), foot transitions only, Eq. 7.3 edge cost d + w_s + w_cap c_cap with
# Swing Phase Discretization (w_cap = 1000, gamma = 0.1), 1 minute. Worst-case CoM:
#   clamber plan experiment=ch7_capturability edge_cost=[distance_ch6,capturability_worst_case]
# the distance-only baseline (w_cap = 0): edge_cost=[distance_ch6]. Fig. 7.7 = this preset on bench.scenes x
# bench.seeds x {baseline, swing, worst_case}, each plan validated and evaluated by the optimiser (10000
# Monte-Carlo runs; 60 plans, about 1.5 h on a 2-core VM):
#   clamber evaluate fig7_7 out=fig7_7        (docs/plugins/capturability.md, "Fig. 7.7 on this machine")
defaults:
  - override /search: ana_star_ch6
  - override /heuristic: dijkstra_grid_ch7
  - override /edge_cost: [distance_ch6, capturability_ch7]
  - override /transition: feet_only
time_limit: 60.0
bench:
  scenes: [narrow_flat, rubble_with_wall, oil_platform, oil_platform_y_wind]
  seeds: 5
