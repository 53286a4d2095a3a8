# @package _global_
# Exp. 2a kinesthetic demonstration (paper V-A.2): a scripted demonstrator drives the arm
# (it lets go faster than the slider teacher); h is recovered per step from the measured
# velocity by eq. 6 and GP-regressed (Fig. 9b). Writes demo_avoid_over_samples.npz.
# Shipped: emds_lab/data/exp2a_demo_samples.npz.
defaults:
  - /task/teach_avoid_over_schema@task
  - override /od: linear
  - override /modulation: exp2a_over
  - override /hs_model: constant
  - override /signal: contact_timer
  - override /plant: pybullet
  - _self_

task:
  name: demo_avoid_over
  duration: 25.0
  x0: [0.55, -0.3, 0.72]
  target: [0.55, 0.3, 0.72]
  z_safe: 0.9
  fixed_h: 0.0
  signal_dim: 1
  teacher:
    kind: avoid_over
    mode: demonstrator
    params: {clearance: 0.03, obstacle_radius: 0.09, rise_time: 0.1, fall_time: 0.5, noise_std: 0.0}
  sample_every: 5
  gp: {length_scale: 0.8, noise_std: 0.1}
od:
  A: 1.0
  attractor: ${task.target}
  max_speed: 0.07
modulation:
  start: ${task.x0}
  target: ${task.target}
  z_safe: ${task.z_safe}
  A: ${od.A}
  max_speed: ${od.max_speed}
hs_model: {value: 0.0, input_dim: 1}  # unused: the teacher holds h
plant:
  world:
    end_effector: probe
    objects:
      - {name: cylinder, nominal_xy: [0.55, -0.16], pose_box: [0.02, 0.04, 3.14159], fixed: false}
      - {name: drill, nominal_xy: [0.55, 0.07], pose_box: [0.02, 0.03, 0.5], fixed: false}
