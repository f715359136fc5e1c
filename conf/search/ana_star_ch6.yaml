# ANA* expanding a random OPEN state with probability epsilon = 0.1 (Ch. VI §6.4; Ch. VII §7.8 too).
# Usage: search=ana_star_ch6
defaults:
  - ana_star
  - _self_
epsilon: 0.1
