# Experiment 1 modulated dynamics: the grasp approach from above, programmed
# (emds_lab.ds.approach.ApproachFromAboveMap), moving with the attractor. Climb while lower
# than `clearance` above the attractor, travel level, descend within `descent_radius` of
# the vertical through it; M = I beyond `radius` (horizontal) and within `identity_radius`.
defaults:
  - exp1_approach_schema
  - _self_
clearance: 0.08
climb_band: 0.03
descent_radius: 0.01
descent_band: 0.02
radius: 0.4
inner_radius: 0.3
identity_radius: 0.005
relative_to_attractor: true
