# GP activation h_s loaded from an artifact written by task=learn_hs.
defaults:
  - learned_schema
  - _self_
path: ???
