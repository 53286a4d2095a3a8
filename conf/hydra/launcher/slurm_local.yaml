# The SLURM code path (submitit) run on this machine, without a cluster: to check a
# study's configs before sending it to SLURM (pip install 'emds-lab[slurm]').
#   emds-lab -m hydra/launcher=slurm_local task=fig1a seed=0,1
# submitit writes each job's stdout/stderr under <sweep dir>/.submitit/.
defaults:
  - submitit_local
  - _self_

timeout_min: 30
cpus_per_task: 1
