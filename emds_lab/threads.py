"""One thread for BLAS and OpenMP, so that a run's numbers do not depend on its caller.

A multi-threaded BLAS sums in another order than a single-threaded one; the last-bit
differences grow into another trajectory. Before this, a single run and
``emds-lab-replay --check`` (two OpenBLAS threads on this 2-core machine) did not reproduce a
sweep's trial (loky gives each worker one thread): every Exp.-2b seed differed. The models'
matrices are small, so threads only contend anyway.

numpy, scipy and scikit-learn each bundle their own BLAS or OpenMP library and read these
variables only when that library loads, often lazily, inside a task's build. So
:func:`single_thread_env` sets them (unless the user did) for what loads later, and
``run_task`` limits what is loaded already with threadpoolctl. Standard library only: the
command-line programs call it before numpy loads.
"""

from __future__ import annotations

import os

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def single_thread_env() -> None:
    """Set every variable of :data:`THREAD_VARS` the user has not set to ``1``."""
    for name in THREAD_VARS:
        os.environ.setdefault(name, "1")
