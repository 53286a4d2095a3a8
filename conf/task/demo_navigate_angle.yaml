# @package _global_
# Exp. 2b demonstration (paper V-B.a): one cylinder on the path, demo_offset (m) to the left
# of it (8 demonstrations: task.demo_offset=-0.045,...,0.045, see the README); the scripted
# demonstrator picks the detour from the true contact angle; h recovered by eq. 6.
# Writes demo_navigate_angle_samples.npz; merged: emds_lab/data/exp2b_demo_samples.npz.
defaults:
  - /task/teach_navigate_angle_schema@task
  - override /od: exp2b_lateral
  - override /modulation: exp2b_lateral
  - override /hs_model: constant
  - override /signal: contact_angle
  - override /plant: pybullet
  - _self_

task:
  name: demo_navigate_angle
  duration: 14.0
  x0: [0.55, -0.3, 0.72]
  target: [0.55, 0.3, 0.72]
  z_safe: 0.9
  fixed_h: 0.5
  signal_dim: 2
  teacher:
    kind: navigate_angle
    mode: demonstrator
    params: {hold: 2.0, fall_time: 2.5, sharpness: 0.12, noise_std: 0.0}
  demo_offset: 0.02
  demo_progress: 0.42
  sample_every: 3
  gp: {length_scale: [0.8, 0.15], noise_std: 0.1, signal_std: 0.5}
od:
  attractor: ${task.target}
  region: {center: [0.55, 0.0, 0.72], radius: 0.22, inner_radius: 0.1}
modulation:
  alpha_deg: ${od.alpha_deg}
  region: ${od.region}
hs_model: {value: 0.5, input_dim: 2}  # unused: the demonstrator holds h
plant:
  world:
    end_effector: probe
    objects:
      - {name: cylinder, pose: [0.55, -0.05, 0.0], fixed: false}
