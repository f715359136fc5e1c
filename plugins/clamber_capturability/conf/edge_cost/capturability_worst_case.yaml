# @package edge_cost.capturability
# As capturability_ch7 with the Worst-case CoM estimate (Eq. 7.5): one check at (r(s), l(s)) per
# swing. Usage: edge_cost=[distance_ch6,capturability_worst_case]
defaults:
  - capturability_ch7
  - _self_
estimator: worst_case
