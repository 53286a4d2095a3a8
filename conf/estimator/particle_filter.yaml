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
# 0-39 per object the two agree within seed noise (`field` in docs/findings.md).
measurement: field
# Sensor resetting at a bottleneck: when a touch leaves fewer than 10 % of the particles'
# effective sample size, half of them are re-seeded from 10,000 prior poses scored on that
# touch (ParticleFilterConfig.reseed_ess). Without it the few survivors of the first touch
# on the drill's body sit at arbitrary places along the body, and resampling keeps only
# those: on dev seeds 0-59 (drill, mode) the grasp rate went 51 -> 58 of 60 (EMDS) and
# 44 -> 53 (LMDS); cylinder and cross, seeds 0-29, stayed at 30 / 30 (docs/results/notes.md).
reseed_ess: 0.1
recovery_candidates: 10000
