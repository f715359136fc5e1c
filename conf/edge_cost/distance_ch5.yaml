# @package edge_cost.distance
# The Eq. 3.2 distance cost with the step weight of Ch. V §5.11 (w_s = 3; w_theta as in Ch. IV).
# Usage: edge_cost=[distance_ch5]
defaults:
  - distance
  - _self_
w_step: 3.0
