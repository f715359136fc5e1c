# The Eq. 6.7 SE(2) grid heuristic with the weights of Ch. VI §6.7 (w_xy = 1, w_s = 3); the Ch. VII
# §7.8 baseline uses the same. Usage: heuristic=dijkstra_grid_ch6
defaults:
  - dijkstra_grid
  - _self_
w_xy: 1.0
w_step: 3.0
