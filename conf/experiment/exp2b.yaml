# @package _global_
# Experiment 2b study: navigate_angle over 50 seeded obstacle layouts x 2 conditions
# (emds: h_s(time since contact, angle) from the 8 demonstrations; ignore: h = 0.5).
#   emds-lab -m experiment=exp2b
#   emds-lab-report <sweep dir> --contrast condition
defaults:
  - override /task: navigate_angle
  - _self_

task:
  plot: false

hydra:
  sweeper:
    params:
      condition: emds,ignore
      seed: range(50)
