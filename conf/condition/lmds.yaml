# @package _global_
# LMDS: h = 1 throughout (the modulated dynamics always active), as in the paper.
defaults:
  - override /hs_model: constant
  - _self_
hs_model:
  value: 1.0
