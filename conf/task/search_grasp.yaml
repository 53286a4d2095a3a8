# @package _global_
# Experiment 1 (paper IV): search the object by touch, then grasp it from above.
# s = particle filter uncertainty; attractor = filter mean at the grasp height.
# condition=emds (default: learned h_s) | condition=lmds (h = 1); object=cylinder|cross|drill.
defaults:
  - /task/search_grasp_schema@task
  - override /od: exp1_linear
  - override /modulation: exp1_approach
  - override /hs_model: exp1_gp
  - override /signal: pf_covariance
  - override /plant: pybullet
  - override /estimator: particle_filter
  - override /object: cylinder
  - _self_

task:
  name: search_grasp
  duration: 30.0
  x0: [0.45, -0.25, 0.77]
plant:
  world:
    dt: 0.0033333333333333335  # 300 Hz physics: as close to 1 kHz as 400 Hz is (README, bench rate)
  plant:
    read_wrench: false  # the wrist force-torque sensor is not used here (saves ~10 % per trial)
