# Original dynamics loaded from an artifact written by task=learn_od (path to its .json).
defaults:
  - learned_schema
  - _self_
path: ???
