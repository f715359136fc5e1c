# @package edge_cost.capturability
# Eq. 7.3's capturability term w_cap c_cap with the settings of §7.8: w_cap = 1000, gamma = 0.1,
# Swing Phase Discretization (Eq. 7.4, n_t = 4), c_cap capped at 100, the shipped Talos classifiers.
# With the distance cost beside it (w_s = 3): edge_cost=[distance_ch6,capturability_ch7]
defaults:
  - capturability
  - _self_
model: learned
estimator: swing
w_cap: 1000.0
gamma: 0.1
swing_samples: 4
c_cap_max: 100.0
