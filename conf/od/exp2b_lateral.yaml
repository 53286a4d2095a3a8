# Exp. 2b original dynamics: linear reaching turned by -alpha (clockwise seen from above)
# inside a central region (bump locality), straight to the attractor outside it.
defaults:
  - exp2b_lateral_schema
  - _self_
A: 1.0
attractor: ???
alpha_deg: 35.0
region:
  center: ???
  radius: 0.22
  inner_radius: 0.1
max_speed: 0.07
