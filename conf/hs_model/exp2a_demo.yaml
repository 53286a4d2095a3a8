# Exp. 2a h_s(time since contact): GP on the samples in emds_lab/data/exp2a_demo_samples.npz
# (regenerate: see README, Experiment 2).
defaults:
  - gp_schema
  - _self_
samples: ${emds_data:exp2a_demo_samples.npz}
length_scale: 0.8
signal_std: 1.0
noise_std: 0.1
prior_mean: 0.0
optimize: false
max_samples: 400
