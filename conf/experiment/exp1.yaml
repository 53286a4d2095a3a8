# @package _global_
# The paper's Experiment 1 study: 3 objects x 2 conditions x 50 seeds = 300 trials of 30 s.
#   emds-lab -m experiment=exp1
#   emds-lab-report <sweep dir> --reference conf/report/exp1_paper.yaml
# Each seed draws the object's pose (x, y, yaw) uniformly in the prior box. Every trial
# runs its 30 s, as in the paper: "stays within to the end" and "not reached" then mean the
# same in every trial. task.stop_after_grasp=2.0 ends a trial 2 s after the grasp holds, at
# 0.37-0.52x the cost; on dev seeds it changed 2 of 240 trials' metrics and no time to reach
# (`stop` in docs/findings.md). Fig. 7 per trial is not drawn
# (emds-lab-replay RUN --plot redraws it from the log).
defaults:
  - override /task: search_grasp
  - _self_

task:
  plot: false

hydra:
  sweeper:
    params:
      object: cylinder,cross,drill
      condition: emds,lmds
      seed: range(50)
