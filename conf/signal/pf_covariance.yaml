# s = the particle filter's position uncertainty: sqrt of the largest eigenvalue of the
# (x, y) covariance over the prior's 1-sigma (1 at the prior, ~0.1 when known to 6 mm).
defaults:
  - pf_covariance_schema
  - _self_
norm: max_eig
scale: 0.05773502691896258
