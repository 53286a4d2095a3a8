# @package _global_
# Fit h_s(s) by GP regression from a teacher's (s, h) samples (source: samples), or from
# demonstrated velocities with the paper's eq. 6 line search (source: velocities, with
# demos recording s and a gpmds_artifact). Keys: emds_lab.learning.HsLearnConfig.
defaults:
  - /task/learn_schema@task
  - _self_
task:
  name: learn_hs
  kind: hs
  learn:
    source: samples
    samples: ${emds_data:hs_samples_1d.npz}
    artifact: hs
