# @package _global_
# Fig. 1(c) variant: the same field as fig1c, but s rises at t = 3 s, so h_s falls to 0:
# the state leaves the limit cycle and converges to the attractor.
defaults:
  - /task/rollout_schema@task
  - override /od: linear
  - override /modulation: programmed
  - override /hs_model: smoothstep
  - override /signal: smooth_step
  - override /plant: kinematic
  - _self_

task:
  name: fig1c_release
  duration: 6.0
  x0: [1.2, 0.4]
  tolerance: 1.0e-3
  limit_cycle_window: 2.0
  plot_extent: [-1.5, 1.5, -1.5, 1.5]
od:
  A: 10.0
  attractor: [0.0, 0.0]
modulation:
  phi_c_deg: 90.0
  locality: {kind: bump, radius: 1.5, inner_radius: 0.5}
hs_model: {s0: 0.0, s1: 1.0, h0: 1.0, h1: 0.0}
signal: {t0: 3.0, t1: 3.5, low: 0.0, high: 1.0}
plant: {dt: 0.002}
