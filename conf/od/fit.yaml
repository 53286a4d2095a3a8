# Original dynamics fitted at task start from a demonstrations file (no artifact written).
defaults:
  - fit_schema
  - _self_
demos: ${emds_data:demos_curved_2d.npz}
method: seds          # seds | linear
attractor: null       # null: mean of the demonstrations' last points
n_components: 3
max_components: 6
seed: 0
