# @package _global_
# Exp. 2a with h_s learned from the kinesthetic demonstrator (eq. 6 + GP) instead of the
# teacher's slider samples.
defaults:
  - override /hs_model: exp2a_demo
  - _self_
