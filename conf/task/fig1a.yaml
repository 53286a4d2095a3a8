# @package _global_
# Paper Fig. 1(a): A = 10 I, phi_c = 81 deg; s rises early and fast, so h_s drops early
# and the spiral gives way to the straight original dynamics.
defaults:
  - /task/rollout_schema@task
  - override /od: linear
  - override /modulation: programmed
  - override /hs_model: smoothstep
  - override /signal: smooth_step
  - override /plant: kinematic
  - _self_

task:
  name: fig1a
  duration: 4.0
  x0: [1.2, 0.4]
  tolerance: 1.0e-3
  plot_extent: [-1.5, 1.5, -1.5, 1.5]
od:
  A: 10.0
  attractor: [0.0, 0.0]
modulation:
  phi_c_deg: 81.0
  locality: {kind: bump, radius: 1.5}
hs_model: {s0: 0.0, s1: 1.0, h0: 1.0, h1: 0.0}
signal: {t0: 0.1, t1: 0.4, low: 0.0, high: 1.0}
plant: {dt: 0.005}
