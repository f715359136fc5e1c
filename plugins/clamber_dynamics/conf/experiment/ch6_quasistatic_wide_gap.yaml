# @package _global_
# Ch. VI §6.7.1 baseline: the quasi-static planner on the wide gap with the same large-step
# transition model and Euclidean heuristic as ch6_dynamic_wide_gap. NB: for Talos a 0.72 m stride
# passes the quasi-static check (the standing foot's CoM polygon lies 0.26 m from the touch-down torso
# point, within reach.com_offset_max = 0.28 m), so this baseline crosses the gap; it fails only with
# the default transition model (transition=contact_projection: strides up to 0.4 m).
defaults:
  - override /search: ana_star
  - override /heuristic: euclidean
  - override /edge_cost: [distance]
  - override /transition: large_steps
env: wide_gap
search: {epsilon: 0.1}
edge_cost:
  distance: {w_theta: 0.0, w_step: 3.0}
heuristic: {w_theta: 0.0, w_step: 3.0}
time_limit: 30.0
