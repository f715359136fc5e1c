# @package _global_
# Ch. VI §6.7.1 baseline: the quasi-static planner on the wide gap with the same large-step
# transition model and Euclidean heuristic as ch6_dynamic_wide_gap, and static balance checked as in
# ch6_quasistatic_baseline (CWC polygon + whole-body IK). The crossing stride is not quasi-static for
# Talos: with the CoM held over the standing foot, the swing foot cannot reach 0.72 m ahead (the IK
# solve fails on balance). The CWC test alone would accept it (the standing foot's polygon lies 0.26 m
# from the touch-down torso point, within reach.com_offset_max = 0.28 m).
defaults:
  - override /search: ana_star
  - override /heuristic: euclidean
  - override /edge_cost: [distance]
  - override /transition: large_steps
  - override /feasibility: [quasistatic, kinematics]
env: wide_gap
search: {epsilon: 0.1}
edge_cost:
  distance: {w_theta: 0.0, w_step: 3.0}
heuristic: {w_theta: 0.0, w_step: 3.0}
time_limit: 30.0
