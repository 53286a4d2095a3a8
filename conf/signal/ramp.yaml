defaults:
  - ramp_schema
  - _self_
t0: 0.0
t1: 1.0
low: 0.0
high: 1.0
