# @package _global_
# Experiment 2a (paper V-A): reach 60 cm along y with the FT probe through two movable
# obstacles (cylinder, drill) drawn on the path from the seed; s = time since the last
# collision; h_s learned from the teacher's slider (condition=exp2a_demo: from the
# demonstrator; condition=ignore: h = 0).
defaults:
  - /task/avoid_over_schema@task
  - override /od: linear
  - override /modulation: exp2a_over
  - override /hs_model: exp2a_teacher
  - override /signal: contact_timer
  - override /plant: pybullet
  - _self_

task:
  name: avoid_over
  duration: 30.0
  x0: [0.55, -0.3, 0.72]
  target: [0.55, 0.3, 0.72]
  z_safe: 0.9
  fixed_h: 0.0
  signal_dim: 1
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
plant:
  world:
    end_effector: probe
    objects:
      - {name: cylinder, nominal_xy: [0.55, -0.16], pose_box: [0.02, 0.04, 3.14159], fixed: false}
      - {name: drill, nominal_xy: [0.55, 0.07], pose_box: [0.02, 0.03, 0.5], fixed: false}
