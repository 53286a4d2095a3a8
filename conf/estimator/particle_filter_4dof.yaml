# The particle filter over (x, y, yaw, dz) with 3,000 particles: the object's height above the
# table is estimated too (uniform prior +-dz_half_extent). Same update period as the planar
# filter; needs the distance-field measurement (measurement: field) to keep up.
defaults:
  - particle_filter
  - _self_
n_particles: 3000
pose_dof: 4
dz_half_extent: 0.02
measurement: field
