# @package _global_
# Experiment 2a study: avoid_over over 50 seeded obstacle layouts x 3 conditions
# (emds: h_s from the teacher's slider samples; exp2a_demo: h_s from the demonstrator via
# eq. 6; ignore: h = 0). ~150 trials, each ends 1 s after reaching (30 s at most).
#   emds-lab -m experiment=exp2a
#   emds-lab-report <sweep dir> --contrast condition
defaults:
  - override /task: avoid_over
  - _self_

task:
  plot: false

hydra:
  sweeper:
    params:
      condition: emds,exp2a_demo,ignore
      seed: range(50)
