# @package edge_cost.dynamics
# The Eq. 6.6 cost with the weights of Ch. VI §6.7: w_xy = 1, w_s = 3, w_dyn = 0.1.
# Usage: edge_cost=[dynamics_ch6]
defaults:
  - dynamics
  - _self_
w_xy: 1.0
w_step: 3.0
w_dyn: 0.1
