"""One thread for BLAS and OpenMP, so that a run's numbers do not depend on its caller.

A multi-threaded BLAS sums in another order than a single-threaded one; the last-bit
differences grow into another trajectory, so a single run or ``emds-lab-replay --check``
with two BLAS threads does not reproduce a sweep's trial, whose worker has one
(``tests/tasks/test_blas_threads.py``). The models' matrices are small, so threads only
contend anyway.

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
