# Linear original dynamics xdot = -A (x - x*). A: a scalar (A * I) or a (d, d) matrix.
defaults:
  - linear_schema
  - _self_
A: 10.0
attractor: [0.0, 0.0]
max_speed: null
