"""``hydra/launcher=local``: Hydra's joblib launcher that ships the sweep's state once.

Hydra's joblib launcher hands every job its own pickled copy of the Hydra context (config
loader and repository), the sweep config and Hydra's singletons (the ConfigStore): about
70 ms to pickle in the sweep process and 150 ms to unpickle in the worker, per job, on
this machine; 300 jobs spend a minute of the 2 cores on it. This launcher pickles that
state once per launch; each job carries the same bytes (copied, not re-pickled) and a
worker unpickles them on its first job and keeps them for the others. Jobs still run
through Hydra's ``run_job``: the same run directories, ``.hydra/`` files, logging and
callbacks. Every ``hydra.launcher`` key of the joblib launcher works the same.
"""

import gc
import hashlib
import logging
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, configure_log, filter_overrides, run_job, setup_globals
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, open_dict

log = logging.getLogger(__name__)


@dataclass
class EMDSJoblibLauncherConf:
    """The joblib launcher's settings (hydra-joblib-launcher's ``JobLibLauncherConf``)."""

    _target_: str = "hydra_plugins.emds_lab_plugins.emds_launcher.EMDSJoblibLauncher"
    n_jobs: int = -1  # concurrent jobs; -1: one per core
    backend: Optional[str] = None  # always loky (threads do not work with Hydra)
    prefer: str = "processes"
    require: Optional[str] = None
    verbose: int = 0
    timeout: Optional[float] = None
    pre_dispatch: str = "2*n_jobs"
    batch_size: str = "auto"
    temp_folder: Optional[str] = None
    max_nbytes: Optional[str] = None
    mmap_mode: str = "r"


ConfigStore.instance().store(group="hydra/launcher", name="emds_joblib",
                             node=EMDSJoblibLauncherConf, provider="emds_lab")

#: Whether this worker process froze its long-lived objects (:func:`_freeze_long_lived`).
_WORKER = {"frozen": False}
#: The unpickled sweep state of this worker process, by the digest of its bytes.
_SHARED: Dict[str, Tuple[HydraContext, DictConfig, TaskFunction, Any]] = {}


def _shared_state(digest: str, blob: bytes) -> Tuple[HydraContext, DictConfig, TaskFunction,
                                                     Any]:
    state = _SHARED.get(digest)
    if state is None:
        _SHARED.clear()  # one sweep at a time per worker
        state = _SHARED[digest] = pickle.loads(blob)
        # Hydra's singletons (ConfigStore, plugins, resolvers) once per worker and sweep:
        # setting them again for every job re-scanned the plugins each time (22 ms a job).
        # A job sets the per-job ones (HydraConfig, JobRuntime) itself.
        Singleton.set_state(state[3])
    return state


def execute_job(idx: int, overrides: Sequence[str], digest: str, blob: bytes) -> JobReturn:
    """One job in a worker, as hydra-joblib-launcher's ``execute_job`` runs it."""
    hydra_context, config, task_function, _ = _shared_state(digest, blob)
    setup_globals()
    sweep_config = hydra_context.config_loader.load_sweep_config(config, list(overrides))
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
    HydraConfig.instance().set_config(sweep_config)
    try:
        return run_job(hydra_context=hydra_context, config=sweep_config,
                       task_function=task_function, job_dir_key="hydra.sweep.dir",
                       job_subdir_key="hydra.sweep.subdir")
    finally:
        _freeze_long_lived()


def _freeze_long_lived() -> None:
    """After a worker's first job: collect once, then freeze what is alive (modules, the
    sweep state, composed templates), once per worker process.

    A full garbage collection walks every tracked object; with scikit-learn, scipy, Hydra
    and the project loaded that is about 2e5 objects and 70-100 ms here, and it came about
    once per trial (Python's own full collections, and loky's ``gc.collect()`` after a job
    when psutil is missing). Frozen objects are left out of every later collection; they
    are the long-lived ones, so nothing is kept that would otherwise be freed (the first
    job's garbage is collected before the freeze).
    """
    if _WORKER["frozen"] or gc.get_freeze_count():
        return
    gc.collect()
    gc.freeze()
    _WORKER["frozen"] = True


def joblib_arguments(settings: Dict[str, Any]) -> Dict[str, Any]:
    """``joblib.Parallel`` keyword arguments from the launcher settings (backend: loky;
    numbers given as strings, e.g. ``batch_size: "4"``, as numbers)."""
    args = {k: v for k, v in settings.items() if k != "_target_"}
    args["backend"] = "loky"
    for key in ("pre_dispatch", "batch_size", "max_nbytes"):
        try:
            if args.get(key) is not None:
                args[key] = int(args[key])
        except ValueError:
            pass
    return args


class EMDSJoblibLauncher(Launcher):
    """Parallel jobs with ``joblib.Parallel`` (loky processes), sweep state shipped once."""

    def __init__(self, **settings: Any) -> None:
        self.settings = settings
        self.config: Optional[DictConfig] = None
        self.task_function: Optional[TaskFunction] = None
        self.hydra_context: Optional[HydraContext] = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction,
              config: DictConfig) -> None:
        self.config, self.task_function, self.hydra_context = config, task_function, hydra_context

    def launch(self, job_overrides: Sequence[Sequence[str]],
               initial_job_idx: int) -> Sequence[JobReturn]:
        # joblib imports numpy: imported here, not when Hydra scans its plugins at start-up
        import cloudpickle
        from joblib import Parallel, delayed

        assert self.config is not None and self.hydra_context is not None
        setup_globals()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        args = joblib_arguments(self.settings)
        log.info("Joblib.Parallel(%s) is launching %d jobs",
                 ",".join(f"{k}={v}" for k, v in args.items()), len(job_overrides))
        log.info("Launching jobs, sweep output dir : %s", sweep_dir)
        for idx, overrides in enumerate(job_overrides):
            log.info("\t#%d : %s", idx, " ".join(filter_overrides(overrides)))
        blob = cloudpickle.dumps((self.hydra_context, self.config, self.task_function,
                                  Singleton.get_state()))
        digest = hashlib.sha256(blob).hexdigest()
        runs: List[JobReturn] = Parallel(**args)(
            delayed(execute_job)(initial_job_idx + idx, overrides, digest, blob)
            for idx, overrides in enumerate(job_overrides))
        return runs


__all__ = ["EMDSJoblibLauncher", "EMDSJoblibLauncherConf", "execute_job", "joblib_arguments"]
