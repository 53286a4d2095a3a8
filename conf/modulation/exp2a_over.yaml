# Exp. 2a modulated dynamics: climb (up and back, climb_angle from the path direction) to
# z_safe, fly level, and let the original dynamics land on the target; exactly inactive
# within target_clearance of the target (locality along the path). The task sets start,
# target, z_safe, A and max_speed (they must match the OD).
defaults:
  - exp2a_over_schema
  - _self_
start: ???
target: ???
z_safe: ???
climb_angle_deg: 110.0
band: 0.05
A: 1.0
max_speed: 0.07
target_clearance: 0.08
behind: 0.15
lateral: 0.2
fade: 0.05
identity_radius: 0.03
