# @package _global_
# Ignore the external signal: h fixed at the task's fixed_h (Exp. 2a: 0, the straight
# reach; Exp. 2b: 0.5, the straight line between the two lateral fields).
defaults:
  - override /hs_model: constant
  - _self_
hs_model:
  value: ${task.fixed_h}
  input_dim: ${task.signal_dim}
