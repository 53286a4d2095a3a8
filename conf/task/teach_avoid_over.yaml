# @package _global_
# Exp. 2a teaching (paper V-A.1): avoid_over with a scripted teacher holding the h slider
# (the PyBullet GUI slider with plant.world.gui=true). Writes teach_avoid_over_samples.npz
# (s, h) and the fitted h_s plot (Fig. 9a). Shipped: emds_lab/data/exp2a_teacher_samples.npz.
defaults:
  - /task/teach_avoid_over_schema@task
  - override /od: linear
  - override /modulation: exp2a_over
  - override /hs_model: constant
  - override /signal: contact_timer
  - override /plant: pybullet
  - _self_

task:
  name: teach_avoid_over
  duration: 25.0
  x0: [0.55, -0.3, 0.72]
  target: [0.55, 0.3, 0.72]
  z_safe: 0.9
  fixed_h: 0.0
  signal_dim: 1
  teacher:
    kind: avoid_over
    mode: teacher
    params: {clearance: 0.06, obstacle_radius: 0.09, rise_time: 0.2, fall_time: 1.5, noise_std: 0.02}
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
