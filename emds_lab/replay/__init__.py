"""Replay a run from its MCAP log: the logged config read as data, the figures redrawn, the
run re-run and compared with everything the log records.

Layer: above :mod:`emds_lab.experiments` and :mod:`emds_lab.tasks` (it reruns their tasks),
below :mod:`emds_lab.sweep` and :mod:`emds_lab.cli`; nothing below imports it.

- :mod:`emds_lab.replay.logged_config`: the ``config`` record parsed under limits, nothing
  evaluated but plain references and the project's registered components.
- :mod:`emds_lab.replay.rerun`: the checked config of a log, ``--plot`` and ``--check``.
- :mod:`emds_lab.replay.check`: the comparison of a rerun with the log, and its verdict.
"""

from .check import DEFAULT_TOLERANCE, LogCompareError, compare_logs
from .logged_config import LogConfigError, config_from_text
from .rerun import (
    LogFormatError,
    RerunError,
    check_format_version,
    check_run,
    config_from_log,
    plot_run,
    replay_config,
    rerun_config,
    safe_name,
    trajectory_from_log,
)

__all__ = ["DEFAULT_TOLERANCE", "LogCompareError", "LogConfigError", "LogFormatError",
           "RerunError", "check_format_version", "check_run", "compare_logs", "config_from_log",
           "config_from_text", "plot_run", "replay_config", "rerun_config", "safe_name",
           "trajectory_from_log"]
