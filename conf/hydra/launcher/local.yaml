# Local parallel sweeps with Hydra's joblib launcher: the default of `emds-lab -m`.
#   emds-lab -m seed='range(8)' task=fig1a,fig1b                      # all cores
#   emds-lab -m hydra.launcher.n_jobs=4 ...                           # 4 trials at a time
#   emds-lab -m hydra/launcher=basic ...                              # one after the other
# Each worker is a separate process (loky) that imports emds_lab once and runs many trials.
defaults:
  - joblib
  - _self_

n_jobs: -1  # -1: one worker per core
