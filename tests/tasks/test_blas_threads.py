"""A run's trajectory does not depend on how many BLAS/OpenMP threads its process has.

A multi-threaded BLAS sums in another order; the last-bit differences grow into another
trajectory. Before :mod:`emds_lab.threads`, a single run or ``emds-lab-replay --check`` on
this 2-core machine (two OpenBLAS threads) did not reproduce a sweep's Exp.-2b trial (one
thread per loky worker): every seed differed. Each case runs in a fresh process, because
the libraries read their thread counts when they load.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from emds_lab.threads import THREAD_VARS
from tests.conftest import REPO

SCRIPT = """
import hashlib, numpy as np
from hydra import compose, initialize_config_dir
import emds_lab.experiments  # registers the experiments' schemas
from emds_lab.paths import CONF_DIR
from emds_lab.tasks.runner import run_task
with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
    cfg = compose("config", overrides=["experiment=exp2b", "seed=0", "task.plot=false",
                                       "log.enabled=false"])
x = np.ascontiguousarray(run_task(cfg, None).trajectory.x)
print(x.shape[0], hashlib.sha1(x.tobytes()).hexdigest())
"""


def _run(threads: str | None) -> str:
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARS}
    if threads is not None:
        env.update({name: threads for name in THREAD_VARS})
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=REPO, env=env, timeout=600,
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.split()[-1]


@pytest.mark.slow
@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs 2 cores for a second thread")
def test_the_same_trajectory_whatever_threads_the_process_allows():
    assert _run(None) == _run("1")


def test_a_users_explicit_thread_count_is_kept(monkeypatch):
    from emds_lab.threads import single_thread_env

    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    for name in THREAD_VARS[1:]:
        monkeypatch.delenv(name, raising=False)
    single_thread_env()
    assert os.environ["OMP_NUM_THREADS"] == "3" and os.environ["OPENBLAS_NUM_THREADS"] == "1"
