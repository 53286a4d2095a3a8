# @package _global_
# Paper Fig. 1(c): phi_c = 90 deg and s = 0 throughout (h_s = 1). On the plateau of the
# locality (l = 1 for r <= 0.5) the modulated velocity is tangential: the state spirals in
# to the circle r = 0.5 and stays on it (limit cycle), neither converging nor diverging.
# Boundedness comes from locality: M = I beyond r = 1.5.
defaults:
  - /task/rollout_schema@task
  - override /od: linear
  - override /modulation: programmed
  - override /hs_model: smoothstep
  - override /signal: constant
  - override /plant: kinematic
  - _self_

task:
  name: fig1c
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
signal: {value: 0.0}
plant: {dt: 0.002}
