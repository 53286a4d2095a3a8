# Smooth map from h0 at s <= s0 to h1 at s >= s1 (paper Fig. 1: 1 at s = 0, 0 at s = 1).
defaults:
  - smoothstep_schema
  - _self_
s0: 0.0
s1: 1.0
h0: 1.0
h1: 0.0
index: 0
input_dim: 1
