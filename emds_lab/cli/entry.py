"""The console scripts' targets: set up the process, then run the program.

Each function calls :func:`start` (the floating-point pin of :mod:`emds_lab.numerics` and
the single-thread variables of :mod:`emds_lab.threads`, both read when numpy and its BLAS
load) and only then imports its program, so that nothing heavy is loaded before. Standard
library only up to that point. Sweep workers and the teachers' runs inherit the variables.
"""

from __future__ import annotations

from emds_lab.numerics import pin
from emds_lab.threads import single_thread_env


def start() -> None:
    """Pin the floating-point code paths and set one BLAS/OpenMP thread for this process
    and its subprocesses (each variable only where the user has not set it)."""
    pin()
    single_thread_env()


def app() -> None:
    """``emds-lab``: :func:`emds_lab.cli.main.main`."""
    start()
    from emds_lab.cli.main import main

    main()


def replay() -> int:
    """``emds-lab-replay``: :func:`emds_lab.cli.replay.main`."""
    start()
    from emds_lab.cli.replay import main

    return main()


def report() -> int:
    """``emds-lab-report``: :func:`emds_lab.cli.report.main`."""
    start()
    from emds_lab.cli.report import main

    return main()


def bench() -> int:
    """``emds-lab-bench``: :func:`emds_lab.cli.bench.main`."""
    start()
    from emds_lab.cli.bench import main

    return main()


def results() -> int:
    """``emds-lab-results``: :func:`emds_lab.cli.results.main`."""
    start()
    from emds_lab.cli.results import main

    return main()
