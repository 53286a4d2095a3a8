# @package _global_
# Learn a GP-MDS reshaping on top of an original dynamics artifact (from task=learn_od):
#   emds-lab task=learn_gpmds task.learn.od_artifact=runs/.../od.json
# Keys: emds_lab.learning.GPMDSLearnConfig. The GP hyper-parameters default to "auto" (from
# the data); the map is kept only where it beats the OD on held-out demonstrations. Its
# rollout guard runs it as a controller does: explicit Euler (guard_method) at guard_dt,
# "auto" = the demonstrations' sampling step; a task whose model runs on a plant sets the
# plant's control period (e.g. task.learn.guard_dt=0.01 for plant=pybullet).
defaults:
  - /task/learn_schema@task
  - _self_
task:
  name: learn_gpmds
  kind: gpmds
  learn:
    demos: ${emds_data:demos_curved_2d.npz}
    od_artifact: ???
    artifact: gp_mds
