# @package edge_cost.distance
# The Eq. 3.2 distance cost with the weights of Ch. VI §6.7 (Eq. 6.6 without d_dyn: w_xy = 1, w_s = 3,
# no turning term); the Ch. VII §7.8 baseline uses the same. Usage: edge_cost=[distance_ch6]
defaults:
  - distance
  - _self_
w_theta: 0.0
w_step: 3.0
