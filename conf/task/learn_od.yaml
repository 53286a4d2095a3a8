# @package _global_
# Fit the original dynamics from demonstrations (SEDS or the stable linear fit); the artifact
# od.json/od.npz goes to the run directory. Keys: emds_lab.learning.ODLearnConfig.
defaults:
  - /task/learn_schema@task
  - _self_
task:
  name: learn_od
  kind: od
  learn:
    demos: ${emds_data:demos_curved_2d.npz}
    method: seds
    n_components: 3
    holdout: [2, 7]
    artifact: od
