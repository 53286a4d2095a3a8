# @package _global_
# Paper Fig. 1(d): slow spiralling OD A = [[0.05, 0.2], [-0.2, 0.05]], phi_c = 160 deg and
# a speed scaling of factor 3; s varies between 0 and 1, which changes the direction of
# rotation and the speed (longer arrows where h_s is high).
defaults:
  - /task/rollout_schema@task
  - override /od: linear
  - override /modulation: programmed
  - override /hs_model: smoothstep
  - override /signal: table
  - override /plant: kinematic
  - _self_

task:
  name: fig1d
  duration: 60.0
  x0: [1.2, 0.4]
  tolerance: 1.0e-2
  plot_extent: [-1.5, 1.5, -1.5, 1.5]
od:
  A: [[0.05, 0.2], [-0.2, 0.05]]
  attractor: [0.0, 0.0]
modulation:
  phi_c_deg: 160.0
  speed_factor: 3.0
  locality: {kind: bump, radius: 1.5}
hs_model: {s0: 0.0, s1: 1.0, h0: 1.0, h1: 0.0}
signal:
  t: [0.0, 8.0, 16.0, 24.0, 32.0, 40.0, 60.0]
  s: [0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0]
plant: {dt: 0.01}
