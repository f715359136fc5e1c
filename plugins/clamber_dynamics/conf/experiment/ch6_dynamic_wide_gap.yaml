# @package _global_
# Ch. VI §6.7.1 wide gap with learned dynamics: as ch6_dynamic, with the large-step foot transition
# model and the Euclidean heuristic (w_s = 3), the baseline's heuristic too, so that the two planners differ
# only in their balance model (see docs/plugins/dynamics.md).
# Usage: clamber plan experiment=ch6_dynamic_wide_gap   (compare: experiment=ch6_quasistatic_wide_gap)
# Strategy options live in each group's own preset (conf/<group>/*.yaml), so that swapping one strategy
# (heuristic=euclidean, edge_cost=[distance], ...) drops that strategy's options with it.
defaults:
  - override /planner: pfs_dynamic
  - override /search: ana_star_ch6
  - override /heuristic: euclidean_ch6
  - override /edge_cost: [dynamics_ch6]
  - override /feasibility: [quasistatic_no_balance, dynamics]
  - override /transition: large_steps
env: wide_gap
time_limit: 30.0
bench:
  scenes: [wide_gap]
  seeds: 5
