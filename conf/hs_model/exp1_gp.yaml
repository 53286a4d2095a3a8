# Experiment 1 h_s(s): GP regression of the scripted teacher's slider samples, shipped in
# emds_lab/data (regenerate: python -m emds_lab.experiments.teachers exp1, see the README).
defaults:
  - gp_schema
  - _self_
samples: ${emds_data:exp1_teacher_samples.npz}
length_scale: 0.15
signal_std: 1.0
noise_std: 0.1
prior_mean: 0.0
optimize: false
