# @package _global_
# Experiment 2b (paper V-B): two opposite lateral fields in a central region (OD turned by
# -alpha, modulation by +2 alpha: heading -alpha + 2 alpha h, straight at h = 0.5);
# s = (time since contact, contact angle with the sensor's 0.4 rad offset); h_s learned from
# 8 demonstrations (eq. 6 + GP). condition=ignore: h = 0.5. Obstacles drawn from the seed.
defaults:
  - /task/navigate_angle_schema@task
  - override /od: exp2b_lateral
  - override /modulation: exp2b_lateral
  - override /hs_model: exp2b_demo
  - override /signal: contact_angle
  - override /plant: pybullet
  - _self_

task:
  name: navigate_angle
  duration: 30.0
  x0: [0.55, -0.3, 0.72]
  target: [0.55, 0.3, 0.72]
  z_safe: 0.9
  fixed_h: 0.5
  signal_dim: 2
od:
  attractor: ${task.target}
  region: {center: [0.55, 0.0, 0.72], radius: 0.22, inner_radius: 0.1}
modulation:
  alpha_deg: ${od.alpha_deg}
  region: ${od.region}
plant:
  world:
    end_effector: probe
    objects:
      - {name: cylinder, nominal_xy: [0.55, -0.08], pose_box: [0.04, 0.03, 3.14159], fixed: false}
      - {name: cross, nominal_xy: [0.55, 0.10], pose_box: [0.05, 0.03, 3.14159], fixed: false}
