defaults:
  - table_schema
  - _self_
t: [0.0, 1.0]
s: [0.0, 1.0]
