# Sweeps on a Ray cluster with Hydra's ray launcher (pip install 'emds-lab[ray]').
#   emds-lab -m hydra/launcher=ray_cluster ...                                # local Ray
#   emds-lab -m hydra/launcher=ray_cluster hydra.launcher.ray.init.address=auto ...
# (address=auto joins the cluster started with `ray start`); the sweep dir must be on a
# file system every node shares.
defaults:
  - ray
  - _self_

ray:
  init:
    address: null  # null: start Ray on this machine
  remote:
    num_cpus: 1  # one core per trial
