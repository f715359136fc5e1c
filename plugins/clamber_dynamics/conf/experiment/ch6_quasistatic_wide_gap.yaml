# @package _global_
# Ch. VI §6.7.1 baseline: the quasi-static planner on the wide gap with the same large-step
# transition model and Euclidean heuristic as ch6_dynamic_wide_gap, and static balance checked as in
# ch6_quasistatic_baseline (CWC polygon + whole-body IK). The crossing stride is not quasi-static for
# Talos: with the CoM held over the standing foot, the swing foot cannot reach 0.72 m ahead (the IK
# solve fails on balance). The CWC test alone would accept it (the standing foot's polygon lies 0.26 m
# from the touch-down torso point, within reach.com_offset_max = 0.28 m).
# Strategy options live in each group's own preset (conf/<group>/*.yaml), so that swapping one strategy
# (heuristic=euclidean, edge_cost=[distance], ...) drops that strategy's options with it.
defaults:
  - override /search: ana_star_ch6
  - override /heuristic: euclidean_ch6
  - override /edge_cost: [distance_ch6]
  - override /transition: large_steps
  - override /feasibility: [quasistatic, kinematics]
env: wide_gap
time_limit: 30.0
bench:
  scenes: [wide_gap]
  seeds: 5
