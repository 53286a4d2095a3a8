"""``emds-lab``: the Hydra app that runs one task (or a sweep with ``-m``).

Start-up is kept short (``--help`` and config errors answer in well under a second): the
runner, the tasks and what they import (pybullet, scipy, scikit-learn, matplotlib, the
Foxglove SDK) are imported when a task runs, not when the module loads; only the config
schemas are imported up front, because Hydra needs them to compose.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

import emds_lab.experiments  # noqa: F401  (registers the config schemas Hydra composes with)
from emds_lab.cli.help import help_flag
from emds_lab.paths import CONF_DIR, missing_conf
from emds_lab.tasks.errors import ConfigError, strict_json

log = logging.getLogger("emds_lab.cli")


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _app(cfg: DictConfig) -> dict:
    # The models use small matrices: BLAS threads only contend (10-20x slower on 2 cores).
    # Set here, not in main(): submitit and ray workers call _app directly.
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _run(cfg)


def _run(cfg: DictConfig) -> dict:
    from emds_lab.sweep import run_trial
    from emds_lab.sweep.progress import TrialProgress
    from emds_lab.tasks.runner import run_task

    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    if hydra_cfg.mode == RunMode.MULTIRUN:
        # Sweep trial: skip it if already complete for this config; a failure is recorded
        # in its run dir and raised as TrialFailed, so the launcher goes on with the others.
        outcome = run_trial(cfg, run_dir, lambda c, d: run_task(c, d).metrics,
                            list(hydra_cfg.overrides.task), label=str(hydra_cfg.job.num))
        print(json.dumps({"run_dir": str(run_dir), "trial": outcome.status,
                          **strict_json(outcome.metrics)}, allow_nan=False))
        return outcome.metrics
    duration = cfg.task.get("duration")
    progress = TrialProgress(float(duration), desc=str(cfg.task.get("name"))) \
        if isinstance(duration, (int, float)) else None  # drawn in a terminal only
    try:
        result = run_task(cfg, run_dir, observers=[progress] if progress else [])
    except ConfigError as err:  # bad input: one line, exit 2 (the runner did not print it)
        print(f"emds-lab: config error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    except Exception:  # the run failed: the runner logged the traceback (and error.txt)
        raise SystemExit(1) from None
    finally:
        if progress is not None:
            progress.close()
    print(json.dumps({"run_dir": str(run_dir), **result.metrics}, allow_nan=False))
    return result.metrics


def main() -> None:
    missing = missing_conf("emds-lab")
    if missing:  # a broken installation: one line, exit 2
        print(missing, file=sys.stderr)
        raise SystemExit(2)
    argv = sys.argv[1:]
    if help_flag(argv) and "--hydra-help" not in argv:
        _print_help(argv)
        return
    run_app()


def _print_help(argv: list[str]) -> None:
    from emds_lab.cli.help import app_help

    try:
        text = app_help(CONF_DIR, argv)
    except Exception as err:  # a bad override given with --help
        print(f"emds-lab: config error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    print(text)


def run_app() -> None:
    """Run the Hydra app with the exit-code contract: 0 done, 1 the run failed, 2 bad input.

    Hydra is asked to raise instead of printing (``HYDRA_FULL_ERROR=1``) so that an error
    in composing the config (a misspelt key, a wrong type, an unknown option) is reported
    as one ``emds-lab: config error:`` line with exit 2, like a bad value. A user who set
    ``HYDRA_FULL_ERROR=1`` gets Hydra's full traceback instead.
    """
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    user_wants_traces = os.environ.get("HYDRA_FULL_ERROR") == "1"
    os.environ["HYDRA_FULL_ERROR"] = "1"
    _sigterm_as_interrupt()
    try:
        with _mode_from_flags(sys.argv[1:]):
            _app()
        _ignore_interrupts()  # the run is complete: its exit code stands
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the trials are closed and marked
        _ignore_interrupts()
        _report_interrupt()
        raise SystemExit(130) from None
    except (HydraException, OmegaConfBaseException, ConfigError) as err:
        if user_wants_traces:
            raise
        print(f"emds-lab: config error: {compose_error(err)}", file=sys.stderr)
        raise SystemExit(2) from None
    except OSError as err:  # Hydra could not create or write the run (or sweep) directory
        if user_wants_traces:
            raise
        key = "hydra.sweep.dir" if {"-m", "--multirun"} & set(sys.argv[1:]) else "hydra.run.dir"
        print(f"emds-lab: config error: {key}: expected a directory this user can create and "
              f"write, got {str(err.filename or '')!r} ({err.strerror or err})", file=sys.stderr)
        raise SystemExit(2) from None
    except Exception as err:  # e.g. a sweep whose trials failed (each has its error.txt)
        if user_wants_traces:
            raise
        if isinstance(err, ValueError) and _raised_by_hydra(err):  # e.g. estimator=null
            print(f"emds-lab: config error: {_null_group(sys.argv[1:]) or compose_error(err)}",
                  file=sys.stderr)
            raise SystemExit(2) from None
        print(f"emds-lab: run failed: {type(err).__name__}: {err}", file=sys.stderr)
        raise SystemExit(1) from None


def _null_group(argv: list[str]) -> str | None:
    """The message for a config group set to null on the command line (``od=null``)."""
    for arg in argv:
        group, _, value = arg.partition("=")
        options = sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml")) \
            if group.replace("/", "").replace("_", "").isalnum() and (CONF_DIR / group).is_dir() \
            else []
        if value == "null" and options:
            return f"{group}: expected an option of conf/{group}/ ({', '.join(options)}), got null"
    return None


def _raised_by_hydra(err: BaseException) -> bool:
    """Whether Hydra's own code raised ``err`` (composing the config or parsing an override:
    bad input), not a task or a launcher."""
    tb = err.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    return tb is not None and str(tb.tb_frame.f_globals.get("__name__", "")).startswith("hydra.")


@contextlib.contextmanager
def _mode_from_flags(argv: list[str]) -> Iterator[None]:
    """Skip Hydra's extra composition that only reads ``hydra.mode`` (about 0.15 s a start).

    Hydra composes the whole config twice per start: once (``Hydra.get_mode``) only to see
    whether the config sets ``hydra.mode``, then for the run. No config in ``conf/`` sets
    ``hydra.mode`` (``tests/cli/test_startup.py`` checks), so here the mode comes from the
    flags alone (``-m`` or not), as Hydra's does when the config leaves it unset. With
    ``hydra.mode=...``, another config directory or search path given, Hydra's own is kept.
    """
    from hydra._internal.hydra import Hydra

    own = any("hydra.mode" in a or "hydra.searchpath" in a for a in argv) or any(
        a.split("=")[0] in ("--config-dir", "-cd", "--config-path", "-cp", "--config-name",
                            "-cn") for a in argv)
    if own or not callable(getattr(Hydra, "get_mode", None)):  # (a Hydra without it: as is)
        yield
        return
    original = Hydra.get_mode
    Hydra.get_mode = lambda self, config_name, overrides: None  # type: ignore[method-assign]
    try:
        yield
    finally:
        Hydra.get_mode = original  # type: ignore[method-assign]


def _sigterm_as_interrupt() -> None:
    """Make SIGTERM of a single run behave like Ctrl-C: ``run.mcap`` closed, exit 130.

    A sweep replaces this handler with its own (:mod:`emds_lab.sweep.interrupt`). A signal
    that arrives inside a log write is held until the record is complete.
    """
    import signal

    from emds_lab.log.interrupts import hold_interrupt

    def interrupt(signum: int, frame: object) -> None:
        if not hold_interrupt(signum):
            raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")

    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, interrupt)


def _ignore_interrupts() -> None:
    """Ignore SIGINT and SIGTERM from here on: the run is stopping, and a second Ctrl-C
    during the shutdown must not end the process by signal instead of with exit 130."""
    import signal

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)


def _report_interrupt() -> None:
    from emds_lab.sweep.interrupt import mark_unfinished, resume_hint

    n_interrupted, n_completed = mark_unfinished()
    resume = resume_hint()
    if resume:
        print(f"emds-lab: interrupted: {n_completed} trial(s) completed, {n_interrupted} "
              f"marked interrupted; to resume (completed trials are skipped): {resume}",
              file=sys.stderr)
    else:
        print("emds-lab: interrupted (run.mcap was closed; the run is incomplete)",
              file=sys.stderr)


def compose_error(err: BaseException) -> str:
    """One line for an error Hydra or OmegaConf raised while composing the config."""
    import dataclasses
    import re

    from omegaconf.errors import OmegaConfBaseException

    cause = err if isinstance(err, OmegaConfBaseException) else err.__cause__
    if isinstance(cause, OmegaConfBaseException) and getattr(cause, "full_key", None):
        key, kind = cause.full_key, getattr(cause, "object_type", None)
        msg = " ".join(str(getattr(cause, "msg", cause)).split()).split(" full_key:")[0]
        if dataclasses.is_dataclass(kind) and msg.startswith("Key '"):
            valid = ", ".join(f.name for f in dataclasses.fields(kind) if f.name != "_target_")
            unknown = str(key).rsplit(".", 1)[-1]
            given = re.search(r"Could not override '([^']+)'", str(err))
            if given and given.group(1).startswith(f"{key}."):
                key = given.group(1)  # the key as the user typed it
            return (f"{key}: expected one of the keys of {kind.__name__}: {valid}; "
                    f"got an unknown key {unknown!r}")
        typed = re.match(r"Value '(.*)' of type '.*' could not be converted to (\w+)", msg)
        if typed:
            return f"{key}: expected a {typed.group(2)}, got {typed.group(1)!r}"
        hint = re.search(r"To append to your config use (\S+)", str(err))
        return f"{key}: {msg}" + (f" (to add the key, write {hint.group(1)})" if hint else "")
    text = str(err).split("Config search path:")[0]  # Hydra's list of search paths: noise
    return " ".join(text.split()) or type(err).__name__


if __name__ == "__main__":
    main()
