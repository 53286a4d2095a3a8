"""emds-lab-replay: summarise, plot or check a run from its MCAP log.

Examples
--------
::

    emds-lab-replay runs/2026-01-01/12-00-00_search_grasp            # summary
    emds-lab-replay runs/.../run.mcap --summary --json               # one JSON object
    emds-lab-replay runs/.../run.mcap --plot out/ --check

Exit codes: 0 success, 1 ``--check`` reported a mismatch (``"ok": false``),
2 the log could not be read or a requested action failed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import emds_lab.experiments  # noqa: F401  (registers the experiments' config schemas)
from emds_lab.log import LogReadError, RunLog, read_run

METRICS_TOPIC = "/metrics"
METRICS_SCHEMA = "emds_lab.Metrics"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="emds-lab-replay",
        description="Summarise, plot or check an emds_lab run from its run.mcap "
                    "(a truncated log of a killed run is salvaged).")
    p.add_argument("path", help="run directory holding run.mcap, or an .mcap file")
    p.add_argument("--summary", action="store_true",
                   help="print topics, message counts, duration and metrics "
                        "(the default when no other action is given)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="DIR", type=Path, help="draw the run's plots into DIR")
    p.add_argument("--check", action="store_true",
                   help="re-run the logged loop and compare it with the log")
    p.add_argument("--allow-any-target", action="store_true",
                   help="with --check / --plot: instantiate any _target_ in the logged config, "
                        "not only emds_lab's own components")
    return p


def _metrics(run_log: RunLog) -> dict | None:
    """The last message on /metrics, if it has the Metrics schema."""
    topics = run_log.topics()
    if METRICS_TOPIC not in topics or topics[METRICS_TOPIC]["schema"] != METRICS_SCHEMA:
        return None
    last = run_log.last_message(METRICS_TOPIC)
    return None if last is None else last[1]


def summarize(run_log: RunLog) -> dict:
    """The summary of a run log as a JSON-ready dict.

    Returns
    -------
    summary : dict
        ``path``, ``salvaged``, ``recovered_messages`` (None unless salvaged),
        ``salvage_note``, ``n_messages``, ``start_t``, ``end_t``, ``duration``,
        ``topics``, ``metadata_names``, ``metrics`` (None without /metrics).
    """
    return {
        "path": str(run_log.path),
        "salvaged": run_log.salvaged,
        "recovered_messages": run_log.n_messages if run_log.salvaged else None,
        "salvage_note": run_log.salvage_note,
        "n_messages": run_log.n_messages,
        "start_t": run_log.start_t,
        "end_t": run_log.end_t,
        "duration": run_log.duration,
        "topics": run_log.topics(),
        "metadata_names": sorted(run_log.metadata),
        "metrics": _metrics(run_log),
    }


def _format_value(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    return "null" if value is None else str(value)


def _print_summary(summary: dict) -> None:
    print(f"log       {summary['path']}")
    print(f"messages  {summary['n_messages']}")
    print(f"time      {summary['start_t']:.6g} s .. {summary['end_t']:.6g} s "
          f"(duration {summary['duration']:.6g} s)")
    if summary["metadata_names"]:
        print(f"metadata  {', '.join(summary['metadata_names'])}")
    topics = summary["topics"]
    if topics:
        width = max(len(t) for t in topics)
        swidth = max(len(v["schema"]) for v in topics.values())
        print("topics")
        for topic, info in topics.items():
            print(f"  {topic:<{width}}  {info['schema']:<{swidth}}  {info['count']:>8d}")
    metrics = summary["metrics"]
    if metrics is None:
        print("metrics   (none: no /metrics message)")
    else:
        print("metrics")
        width = max((len(k) for k in metrics), default=0)
        for key, value in metrics.items():
            print(f"  {key:<{width}}  {_format_value(value)}")


def _jsonable(obj: object) -> object:
    """Paths and numpy values from the task functions, as plain JSON."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if hasattr(obj, "tolist"):
        return _jsonable(obj.tolist())
    return obj


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 check mismatch, 2 error)."""
    args = _parser().parse_args(argv)
    want_summary = args.summary or (args.plot is None and not args.check)
    out: dict = {}
    status = 0
    try:
        run_log = read_run(args.path)
        if run_log.salvaged:
            print(f"emds-lab-replay: {run_log.path} was incomplete (run killed?): salvaged "
                  f"{run_log.n_messages} messages; {run_log.salvage_note}", file=sys.stderr)
        if want_summary:
            summary = summarize(run_log)
            if args.json:
                out.update(summary)
            else:
                _print_summary(summary)
        else:
            out.update({"path": str(run_log.path), "salvaged": run_log.salvaged,
                        "recovered_messages": run_log.n_messages if run_log.salvaged else None})
        if args.plot is not None:
            from emds_lab.tasks.replay import plot_run

            paths = [str(p) for p in plot_run(run_log, args.plot,
                                                allow_any_target=args.allow_any_target)]
            out["plots"] = paths
            if not args.json:
                for p in paths:
                    print(f"plot      {p}")
        if args.check:
            from emds_lab.tasks.replay import check_run

            result = _jsonable(check_run(run_log, allow_any_target=args.allow_any_target))
            out["check"] = result
            if isinstance(result, dict) and result.get("ok") is False:
                status = 1
            if not args.json:
                print("check")
                for key, value in (result.items() if isinstance(result, dict) else []):
                    print(f"  {key}  {_format_value(value)}")
    except (LogReadError, ValueError, KeyError, OSError, ImportError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"emds-lab-replay: error: {msg}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(_jsonable(out), indent=None, allow_nan=False))
    return status


if __name__ == "__main__":
    raise SystemExit(main())
