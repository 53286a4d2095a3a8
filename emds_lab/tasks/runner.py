"""Run one task from a composed config: build, loop, log to MCAP, metrics, plots."""

from __future__ import annotations

import functools
import json
import logging
import subprocess
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig
from threadpoolctl import threadpool_limits

import emds_lab
from emds_lab.log import FORMAT_VERSION
from emds_lab.log.writer import LiveViewError, MCAPLogHandler, RunLogger
from emds_lab.numerics import report as numerics_report
from emds_lab.threads import single_thread_env

from .base import Task, build_component, resolved_yaml
from .errors import ConfigError, strict_json
from .loop import LoopParts, Step, Trajectory, jsonable
from .validation import check_host, validate

log = logging.getLogger(__name__)

STATE_TOPIC = "/loop/state"
METRICS_TOPIC = "/metrics"


@dataclass
class RunResult:
    metrics: dict[str, Any]
    trajectory: Trajectory | None
    run_dir: Path | None


class LoopLogger:
    """Observer that writes the loop state every ``state_every`` steps and the task's scene
    every ``scene_every`` steps.

    State messages are written in groups of up to ``state_batch`` (and before each scene,
    and by :meth:`flush`, which the loop calls when it ends, however it ends): written one
    by one between physics steps they cost twice as much (the writes and the loop around
    them run cold in the caches; ``emds-lab-bench trial``). A group is at most 0.2 s of plant
    time at the defaults, less than the writer's own open chunk (``log.flush_interval_s``)
    holds; with a live view (``live=True``) every message goes out at once.
    """

    def __init__(self, logger: RunLogger, state_every: int = 1, scene_every: int = 20,
                 live_wait_s: float = 0.0, live: bool = False, state_batch: int = 20) -> None:
        self.logger = logger
        self.live_wait_s = float(live_wait_s)
        self.task: Task | None = None
        self.parts: LoopParts | None = None
        self.state_every, self.scene_every = max(1, state_every), max(1, scene_every)
        self.state_batch = 1 if live else max(1, int(state_batch))
        self._pending: list[tuple[dict, float]] = []

    def bind(self, task: Task, parts: LoopParts) -> None:
        self.task, self.parts = task, parts

    def flush(self) -> None:
        """Write the state messages held back."""
        pending, self._pending = self._pending, []
        if pending:
            self.logger.write_many(STATE_TOPIC, "emds_lab.LoopState", pending)

    def on_step(self, step: Step) -> None:
        if step.k % self.state_every == 0:
            msg = {
                "t": step.obs.t,
                "x": step.obs.x,
                "xdot": step.obs.xdot,
                "xdot_des": step.xdot_des,
                "s": step.s,
                "h": step.h,
                "attractor": step.attractor,
            }
            if step.extra:
                msg["extra"] = step.extra
            self._pending.append((msg, step.obs.t))
            if len(self._pending) >= self.state_batch:
                self.flush()
        if step.k % self.scene_every == 0:
            self.flush()  # the log stays in time order
            self.task.log_scene(self.logger, step, self.parts)
        if step.k == 0 and self.live_wait_s > 0:  # the first step's channels now exist
            self.logger.wait_for_live_client(self.live_wait_s)


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The commit of the emds_lab checkout, or '' when the package is not a checkout's (an
    installed wheel, even inside another repository; asked once per process: a sweep worker
    runs many trials)."""
    package = Path(emds_lab.__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD", "--show-toplevel"],
            cwd=package,
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    lines = out.stdout.split()
    if out.returncode != 0 or len(lines) != 2 or Path(lines[1]).resolve() != package.parent:
        return ""
    return lines[0]


def live_options(log_cfg: Any, write_log: bool = True) -> dict[str, Any]:
    """``RunLogger`` keywords of the live view (``log.live``, ``log.live_host``, ``log.live_port``).

    Raises
    ------
    ConfigError
        If ``log.live_port`` is not a TCP port, or the live view is asked for without a log.
    """
    if log_cfg.get("live", False) is not True:
        return {}
    port = log_cfg.get("live_port", 8765)
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ConfigError(f"config key 'log.live_port': expected a TCP port in 0..65535 "
                          f"(0 = any free port), got {port!r}")
    if not write_log:
        raise ConfigError("config key 'log.live': the live view serves the run's log; "
                          "it needs log.enabled=true")
    return {"live_port": port, "live_host": str(log_cfg.get("live_host", "127.0.0.1"))}


def run_task(
    cfg: DictConfig,
    run_dir: str | Path | None,
    write_log: bool | None = None,
    observers: list[Any] = (),
) -> RunResult:
    """Run the task a config describes.

    The config is checked (:func:`~emds_lab.tasks.validation.validate`, and what it needs
    of this machine, :func:`~emds_lab.tasks.validation.check_host`) before anything is
    built. ``run.mcap`` is opened first, so a run that fails early still has its error in
    the log and in ``error.txt`` (with the traceback, which the console never shows for a
    config error).

    Parameters
    ----------
    cfg : DictConfig
        A composed config (``emds-lab`` composes it with Hydra; tests use ``compose``).
    run_dir : Path or None
        Where ``run.mcap``, ``metrics.json`` and plots go; None runs without writing files.
    write_log : bool, optional
        Overrides ``cfg.log.enabled``.
    observers : list
        Extra loop observers (``on_step(step)``), e.g. a progress bar.

    Raises
    ------
    ConfigError
        Bad input (a config value, a builder's or a loader's rejection). Not logged to
        the console here: the command line prints it, once.
    Exception
        Anything else: the run failed (logged with its traceback).
    """
    run_dir = Path(run_dir) if run_dir is not None else None
    if run_dir is not None:
        try:
            run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ConfigError(f"run directory {str(run_dir)!r}: expected a directory this "
                              f"user can create and write ({err.strerror or err})") from None
    log_cfg = cfg.get("log") or {}
    if write_log is None:
        write_log = log_cfg.get("enabled", True) is not False
    live, live_error = {}, None
    try:
        live = live_options(log_cfg, bool(write_log))
    except ConfigError as err:
        live_error = err
    logger = None
    if write_log and run_dir is not None:
        try:
            logger = RunLogger(run_dir / "run.mcap", flush_interval_s=_flush_interval(log_cfg),
                               **live)
        except LiveViewError as err:  # still log the run's failure to its file
            live_error = ConfigError(f"config key 'log.live_port': {err}; choose a free port, "
                                     "or 0 for any")
            logger = RunLogger(run_dir / "run.mcap", flush_interval_s=_flush_interval(log_cfg))
    handler = None
    if logger is not None:
        handler = MCAPLogHandler(logger)
        logging.getLogger("emds_lab").addHandler(handler)
    try:
        if live_error is not None:
            raise live_error
        validate(cfg)
        check_host(cfg)
        if logger is not None:
            logger.add_metadata("config", {"yaml": resolved_yaml(cfg)})
        rng = np.random.default_rng(int(cfg.seed))
        task: Task = build_component(cfg, "task")
        numerics = numerics_report()
        if not numerics["pinned"]:
            log.debug("floating-point code paths not pinned (%s): this machine's trials may "
                      "differ from another's in the last bits (emds_lab.numerics)", numerics)
        if logger is not None:
            logger.add_metadata("run", {
                "format_version": str(FORMAT_VERSION),
                "seed": str(cfg.seed),
                "task": task.name,
                "emds_lab_version": emds_lab.__version__,
                "git_commit": git_commit(),
                "numerics": json.dumps(numerics, sort_keys=True),
                # what reaches /log: emds-lab-replay --check reruns at the same level
                "log_level": logging.getLevelName(logging.getLogger("emds_lab")
                                                  .getEffectiveLevel()),
            })
        task.run_dir = run_dir
        task.logger = logger
        loggers = (
            [LoopLogger(logger, cfg.log.state_every, cfg.log.scene_every,
                        float(log_cfg.get("live_wait_s", 0.0)) if live else 0.0,
                        live=bool(live))]
            if logger is not None
            else []
        )
        # one BLAS/OpenMP thread whoever calls (emds_lab.threads): the libraries loaded
        # already by threadpoolctl, those a builder loads later by the environment
        single_thread_env()
        with threadpool_limits(limits=1):
            metrics, traj = task.execute(cfg, rng, loggers + list(observers))
        metrics = strict_metrics(metrics)
        if logger is not None:
            t_end = float(traj.t[-1]) if traj is not None else 0.0
            logger.write(METRICS_TOPIC, "emds_lab.Metrics", metrics, t_end)
        if run_dir is not None:
            (run_dir / "metrics.json").write_text(
                json.dumps(metrics, indent=2, allow_nan=False) + "\n")
            if traj is not None:
                for path in task.plots(traj, run_dir, cfg):
                    log.info("wrote %s", path)
        return RunResult(metrics, traj, run_dir)
    except ConfigError as err:
        if handler is not None:  # into run.mcap, not to the console (the CLI prints it)
            handler.handle(log.makeRecord(log.name, logging.ERROR, __file__, 0,
                                          "config error: %s", (err,), None))
        if run_dir is not None:
            (run_dir / "error.txt").write_text(f"config error: {err}\n\n{traceback.format_exc()}")
        raise
    except Exception as err:
        log.error("run failed: %s: %s", type(err).__name__, err, exc_info=True)
        if run_dir is not None:
            (run_dir / "error.txt").write_text(traceback.format_exc())
        raise
    finally:
        if handler is not None:
            logging.getLogger("emds_lab").removeHandler(handler)
        if logger is not None:
            logger.close()


def _flush_interval(log_cfg: Any) -> float:
    """``log.flush_interval_s`` if usable, else the default (validate reports it)."""
    value = log_cfg.get("flush_interval_s", 1.0) if hasattr(log_cfg, "get") else 1.0
    try:
        value = float(value)
    except (TypeError, ValueError):
        return 1.0
    return value if 0.0 < value < float("inf") else 1.0


def strict_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """Metrics as strict JSON values: numpy to Python, non-finite numbers to None."""
    return {k: strict_json(jsonable(v)) for k, v in metrics.items()}


__all__ = ["ConfigError", "RunResult", "run_task", "strict_metrics", "STATE_TOPIC", "METRICS_TOPIC"]
