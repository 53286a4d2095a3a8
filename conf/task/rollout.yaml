# @package _global_
# A plain kinematic rollout of whatever od / modulation / hs_model / signal are selected,
# e.g. with learned models:
#   emds-lab task=rollout od=learned od.path=runs/.../od.json \
#            modulation=gp_mds modulation.path=runs/.../gp_mds.json \
#            hs_model=learned hs_model.path=runs/.../hs.json signal=ramp
defaults:
  - /task/rollout_schema@task
  - _self_
task:
  name: rollout
  duration: 5.0
  x0: [0.8, 0.6]
  tolerance: 1.0e-2
