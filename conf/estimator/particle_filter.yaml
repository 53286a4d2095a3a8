# Particle filter over the object's (x, y, yaw) from touch, with virtual measurements from
# a cloned PyBullet world (emds_lab.estimation, emds_lab.sim.clone). The prior is the box
# the object's pose is drawn from. Every key and its default: ParticleFilterConfig
# (emds_lab/estimation/config.py) plus table_margin and clone (experiments/exp1/schemas.py).
defaults:
  - particle_filter_schema
  - _self_
nominal_xy: ${object.nominal_xy}
prior_half_extent: ${object.pose_box}
# Skip an update when no joint moved more than 2 mrad since the last fused one and the same
# links sense contact: holding the grasp then costs nothing (at 1e-4 rad the settled grasp's
# micro-motions kept all 300 particles evaluated 5 times a second: 6 s of a 30-s trial).
static_joint_tol: 0.002
# What a particle's pose would make the hand feel, from the cloned PyBullet world: "field"
# (its distance field searched by a compiled kernel, emds_lab.sim.clone_field: 10-30x more
# particle evaluations/s) or "live" (one getClosestPoints query per particle). On dev seeds
# 0-39 per object the two agree within seed noise (`emds-lab-bench field`, README, Exp. 1).
measurement: field
