# The Eq. 6.7 SE(2) grid heuristic as in Ch. V §5.11: 0.15 m cells, 12 heading cells (30°), w_s = 3.
# Usage: heuristic=dijkstra_grid_ch5
defaults:
  - dijkstra_grid
  - _self_
w_step: 3.0
resolution: 0.15
heading_bins: 12
