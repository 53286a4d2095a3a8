defaults:
  - constant_schema
  - _self_
value: 0.0
