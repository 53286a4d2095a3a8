# Logistic from h0 (s << s0) to h1 (s >> s1); 1 % / 99 % of the way at s0 / s1.
defaults:
  - logistic_schema
  - _self_
s0: 0.0
s1: 1.0
h0: 1.0
h1: 0.0
index: 0
input_dim: 1
