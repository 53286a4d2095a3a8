# SLURM cluster sweeps with Hydra's submitit launcher (pip install 'emds-lab[slurm]').
# One SLURM job (array task) per trial; the sweep dir must be on a shared file system.
#   emds-lab -m hydra/launcher=slurm hydra.launcher.partition=PARTITION \
#     experiment=exp1 seed='range(50)' object=cylinder,cross,drill condition=emds,lmds
# Resume after an interruption: the same command plus hydra.sweep.dir=<the first sweep dir>.
# Every key of submitit_slurm can be overridden: hydra.launcher.account=..., .qos=...,
# .additional_parameters='{mail-type: END}', .setup='[module load python]'.
defaults:
  - submitit_slurm
  - _self_

timeout_min: 30  # per trial; a trial of Experiment 1 is 30 s of simulated time
cpus_per_task: 1  # the trial loop is single-threaded
mem_gb: 2
array_parallelism: 256  # trials running at once
