# Programmed modulation (paper III-D): phi(x) = l(x) phi_c, kappa(x) = l(x) (k - 1).
defaults:
  - programmed_schema
  - _self_
dim: 2
phi_c_deg: 81.0
speed_factor: 1.0
axis: null            # rotation axis mu_R, needed in 3-D
locality:
  kind: bump          # bump (exactly 0 beyond radius) | gaussian | none
  center: null        # default: origin of the map's frame
  radius: 1.5
  inner_radius: 0.0   # plateau of l = 1
kappa_min: -0.9
kappa_max: 10.0
identity_radius: 0.0  # > 0: M = I near the attractor
relative_to_attractor: false
