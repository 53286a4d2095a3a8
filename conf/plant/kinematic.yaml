# Kinematic integrator of xdot = M(x, s) f(x) (s held over each step).
defaults:
  - kinematic_schema
  - _self_
dt: 0.005
x0: null
method: rk4
