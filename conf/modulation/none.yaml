# No modulation: the original dynamics alone.
defaults:
  - none_schema
  - _self_
dim: 2
