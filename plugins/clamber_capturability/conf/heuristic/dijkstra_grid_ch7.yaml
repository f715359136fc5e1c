# The Eq. 7.8 heuristic h = d_Dijkstra + w_s d_Dijkstra / Δd_max on the 8-connected SE(2) grid of a
# floating box (the core's dijkstra_grid), with w_s = 3 of §7.8. Usage: heuristic=dijkstra_grid_ch7
defaults:
  - dijkstra_grid
  - _self_
w_xy: 1.0
w_step: 3.0
