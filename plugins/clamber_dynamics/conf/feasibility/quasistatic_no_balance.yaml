# @package feasibility.quasistatic
# The quasistatic checker without its static balance test: with the learned dynamics classifier
# (feasibility=[quasistatic_no_balance, dynamics]) balance is judged dynamically (Ch. VI §6.7).
defaults:
  - quasistatic
  - _self_
balance: false
