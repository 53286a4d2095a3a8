defaults:
  - step_schema
  - _self_
t_step: 1.0
low: 0.0
high: 1.0
