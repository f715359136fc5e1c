# The Eq. 3.3 Euclidean heuristic estimating the Ch. VI §6.7 cost (w_s = 3, no turning term): the
# wide-gap experiments' heuristic. Usage: heuristic=euclidean_ch6
defaults:
  - euclidean
  - _self_
w_theta: 0.0
w_step: 3.0
