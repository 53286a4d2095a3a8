# GP regression of h on s (squared-exponential + noise), from a samples file
# (.npz with arrays s (n,) or (n, m) and h (n,)) or inline s / h lists.
defaults:
  - gp_schema
  - _self_
samples: null
s: null
h: null
length_scale: 0.1
signal_std: 1.0
noise_std: 0.05
prior_mean: 0.0
optimize: false
