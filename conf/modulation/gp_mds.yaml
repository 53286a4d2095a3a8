# GP-MDS reshaping loaded from an artifact written by task=learn_gpmds. Use it with the OD
# it was learned on (od=learned od.path=<the od artifact>).
defaults:
  - gp_mds_schema
  - _self_
path: ???
identity_radius: null  # null: the identity ball fitted with the map (5 % of the data scale)
