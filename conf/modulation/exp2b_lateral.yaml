# Exp. 2b modulated dynamics: the opposite lateral field, R_z(2 alpha l(x)) on top of the
# -alpha OD: heading -alpha + 2 alpha h in the region (h = 0.5: straight line).
defaults:
  - exp2b_lateral_schema
  - _self_
alpha_deg: 35.0
region:
  center: ???
  radius: 0.22
  inner_radius: 0.1
