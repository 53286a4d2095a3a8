# emds_lab: the primary config. Every part of the loop is a config group; a task file
# (conf/task/*.yaml) picks the parts it needs with "override /group: option".
defaults:
  - base_config
  - od: linear
  - modulation: programmed
  - hs_model: smoothstep
  - signal: smooth_step
  - plant: kinematic
  - task: fig1a
  - _self_

seed: 0

hydra:
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}_${task.name}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
