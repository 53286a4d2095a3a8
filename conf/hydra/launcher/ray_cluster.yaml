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
    # hydra-ray-launcher 1.2.2 defaults this to 75 MiB, which Ray 2 refuses when joining a
    # running cluster (address=auto); null lets Ray choose (and is required to join).
    object_store_memory: null
  remote:
    num_cpus: 1  # one core per trial
