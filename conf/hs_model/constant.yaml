# h_s(s) = value: 1 is LMDS (always modulated), 0 the original dynamics.
defaults:
  - constant_schema
  - _self_
value: 1.0
input_dim: 1
