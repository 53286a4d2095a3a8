# Piecewise-linear table (s_i, h_i).
defaults:
  - table_schema
  - _self_
s: [0.0, 0.5, 1.0]
h: [1.0, 0.5, 0.0]
index: 0
input_dim: 1
