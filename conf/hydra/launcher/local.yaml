# Local parallel sweeps with joblib: the default of `emds-lab -m`.
#   emds-lab -m seed='range(8)' task=fig1a,fig1b                      # all cores
#   emds-lab -m hydra.launcher.n_jobs=4 ...                           # 4 trials at a time
#   emds-lab -m hydra/launcher=basic ...                              # one after the other
#   emds-lab -m hydra/launcher=joblib ...                             # Hydra's own joblib launcher
# Each worker is a separate process (loky) that imports emds_lab once and runs many trials.
# It is Hydra's joblib launcher (same settings) that sends the sweep's Hydra state to each
# worker once instead of with every trial (hydra_plugins/emds_lab_plugins/emds_launcher.py).
defaults:
  - emds_joblib
  - _self_

n_jobs: -1  # -1: one worker per core
