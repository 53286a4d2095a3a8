# Exp. 2b h_s(time since contact, contact angle): GP on the 8 demonstrations' eq. 6
# estimates (emds_lab/data/exp2b_demo_samples.npz). prior_mean 0.5 (straight line) far from
# the data, unlike the paper's zero-mean GP (its footnote 3).
defaults:
  - gp_schema
  - _self_
samples: ${emds_data:exp2b_demo_samples.npz}
length_scale: [0.8, 0.15]
signal_std: 0.5
noise_std: 0.1
prior_mean: 0.5
optimize: false
max_samples: 500
