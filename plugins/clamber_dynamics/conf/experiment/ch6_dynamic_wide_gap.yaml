# @package _global_
# Ch. VI §6.7.1 wide gap with learned dynamics: as ch6_dynamic, with the large-step foot transition
# model and the Euclidean heuristic (w_s = 3): the Eq. 6.7 grid heuristic has no walking cell in the
# gap, so it is infinite on the start side (see docs/plugins/dynamics.md).
# Usage: clamber plan experiment=ch6_dynamic_wide_gap   (compare: experiment=ch6_quasistatic_wide_gap)
defaults:
  - override /planner: pfs_dynamic
  - override /search: ana_star
  - override /heuristic: euclidean
  - override /edge_cost: [dynamics]
  - override /feasibility: [quasistatic, dynamics]
  - override /transition: large_steps
env: wide_gap
search: {epsilon: 0.1}
edge_cost:
  dynamics: {w_xy: 1.0, w_step: 3.0, w_dyn: 0.1}
heuristic: {w_theta: 0.0, w_step: 3.0}
feasibility:
  quasistatic: {balance: false}
time_limit: 30.0
