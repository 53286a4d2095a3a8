# emds_lab: the primary config. Every part of the loop is a config group; a task file
# (conf/task/*.yaml) picks the parts it needs with "override /group: option".
defaults:
  - base_config
  - od: linear
  - modulation: programmed
  - hs_model: smoothstep
  - signal: smooth_step
  - plant: kinematic
  - estimator: null
  - object: null
  - task: search_grasp  # `emds-lab` alone runs one EMDS search-and-grasp trial
  - condition: null   # emds | lmds | ... (conf/condition/, @package _global_)
  - experiment: null  # study presets (conf/experiment/, @package _global_)
  - override hydra/launcher: local  # -m runs trials in parallel (joblib, all cores)
  - override hydra/sweeper: emds  # the basic sweep without composing every job up front
  - _self_

seed: 0
# log.*: enabled, flush_interval_s, state_every, scene_every, live, live_host, live_port,
# live_wait_s (defaults in emds_lab/tasks/schemas.py LogConf; README "Logs")

hydra:
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}_${task.name}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [sweep.rerun]  # a forced rerun writes into the same run dirs
  callbacks:
    sweep_progress:  # progress bar of -m sweeps (quiet without a terminal or with CI=true)
      _target_: emds_lab.sweep.callbacks.SweepProgress
