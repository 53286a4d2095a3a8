"""emds-lab-replay: summarise, plot or check a run from its MCAP log.

Examples
--------
::

    emds-lab-replay runs/2026-01-01/12-00-00_search_grasp            # summary
    emds-lab-replay runs/.../run.mcap --summary --json               # one JSON object
    emds-lab-replay runs/.../run.mcap --plot out/ --check
    emds-lab-replay runs/.../run.mcap --animate search.gif

Exit codes: 0 success, 1 ``--check`` reported a mismatch (``"ok": false``),
2 the log could not be read, its config was refused, a requested action failed, or the
file is over a reading budget (:mod:`emds_lab.budgets`; what was read before is still
summarised).

A log may come from anyone: see :mod:`emds_lab.replay.logged_config` for what is refused in
its config and :mod:`emds_lab.log.scan` for how damage is read past and reported. Text
from the log is printed with control characters escaped.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import emds_lab.experiments  # noqa: F401  (registers the experiments' config schemas)
from emds_lab.args import ArgumentParser
from emds_lab.log import LogReadError, RunLog, read_run
from emds_lab.replay.rerun import RerunError

METRICS_TOPIC = "/metrics"
METRICS_SCHEMA = "emds_lab.Metrics"


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog="emds-lab-replay",
        description="Summarise, plot or check an emds_lab run from its run.mcap "
                    "(a truncated log of a killed run is salvaged).")
    p.add_argument("path", help="run directory holding run.mcap, or an .mcap file")
    p.add_argument("--summary", action="store_true",
                   help="print topics, message counts, duration and metrics "
                        "(the default when no other action is given)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="DIR", type=Path, help="draw the run's plots into DIR")
    p.add_argument("--animate", metavar="FILE.gif", type=Path,
                   help="write an animated GIF of the run to FILE.gif and nowhere else: the "
                        "top view of an Exp. 1 trial (search_grasp) or the path of a 2-D "
                        "rollout over its field (fig1a-fig1d); 20 to 200 frames of "
                        "640 x 480 pixels at 10 frames/s (pillow, no ffmpeg)")
    p.add_argument("--check", action="store_true",
                   help="re-run the logged loop and compare it with the log")
    p.add_argument("--allow-any-target", action="store_true",
                   help="with --check / --plot / --animate: instantiate any _target_ in the "
                        "logged config, not only emds_lab's own components (prints what it "
                        "will run)")
    p.add_argument("--tolerance", type=float, default=None, metavar="TOL",
                   help="with --check: a logged number matches the rerun when "
                        "|logged - rerun| <= TOL * max(1, |rerun|) (default 1e-9)")
    return p


def _clean(text: object) -> str:
    """Text from a log, safe to print on a terminal (control characters escaped)."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _short(value: object, limit: int = 200) -> str:
    """A value from a log for one line of text: escaped, cut at ``limit`` characters."""
    text = _clean(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def _metrics(run_log: RunLog) -> tuple[dict | None, str | None]:
    """The last message on /metrics, if it has the Metrics schema, and why it cannot be
    decoded (None if it can)."""
    topics = run_log.topics()
    if METRICS_TOPIC not in topics or topics[METRICS_TOPIC]["schema"] != METRICS_SCHEMA:
        return None, None
    try:
        last = run_log.last_message(METRICS_TOPIC)
    except LogReadError as exc:
        return None, exc.reason
    return (None if last is None else last[1]), None


def summarize(run_log: RunLog) -> dict:
    """The summary of a run log as a JSON-ready dict.

    Returns
    -------
    summary : dict
        ``path``, ``salvaged``, ``damaged``, ``recovered_messages`` (None unless
        salvaged), ``lost_messages`` (None without the file's summary), ``problems``
        (lost byte ranges, CRC mismatches), ``salvage_note``, ``n_messages``,
        ``start_t``, ``end_t``, ``duration``, ``topics``, ``metadata_names``,
        ``metrics`` (None without /metrics or when it cannot be decoded), ``metrics_error``
        (why it cannot be decoded, else None).
    """
    metrics, metrics_error = _metrics(run_log)
    return {
        "path": str(run_log.path),
        "salvaged": run_log.salvaged,
        "damaged": run_log.damaged,
        "recovered_messages": run_log.n_messages if run_log.salvaged else None,
        "lost_messages": run_log.lost_messages,
        "problems": run_log.problems,
        "salvage_note": run_log.salvage_note,
        "n_messages": run_log.n_messages,
        "start_t": run_log.start_t,
        "end_t": run_log.end_t,
        "duration": run_log.duration,
        "topics": run_log.topics(),
        "metadata_names": sorted(run_log.metadata),
        "metrics": metrics,
        "metrics_error": metrics_error,
    }


def _format_value(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    return "null" if value is None else str(value)


def _integrity_lines(info: dict) -> list[str]:
    lines = []
    if info.get("salvaged"):
        lost = info.get("lost_messages")
        lines.append(f"integrity salvaged: recovered {info['recovered_messages']} messages"
                     + (f", lost {lost}" if lost is not None else ", lost: unknown (no summary)"))
    for p in info.get("problems", []):
        where = f"bytes {p['start']}..{p['end']}" if p["start"] is not None else "-"
        lines.append(f"  {p['kind']:<12} {where:<22} {_clean(p['what'])}")
    return lines


def _print_summary(summary: dict) -> None:
    print(f"log       {_clean(summary['path'])}")
    print(f"messages  {summary['n_messages']}")
    for line in _integrity_lines(summary):
        print(line)
    print(f"time      {summary['start_t']:.6g} s .. {summary['end_t']:.6g} s "
          f"(duration {summary['duration']:.6g} s)")
    if summary["metadata_names"]:
        print(f"metadata  {_clean(', '.join(summary['metadata_names']))}")
    topics = summary["topics"]
    if topics:
        width = min(60, max(len(_clean(t)) for t in topics))
        swidth = min(60, max(len(_clean(v["schema"])) for v in topics.values()))
        print("topics")
        for topic, info in topics.items():
            print(f"  {_clean(topic):<{width}}  {_clean(info['schema']):<{swidth}}  "
                  f"{info['count']:>8d}")
    metrics = summary["metrics"]
    if summary.get("metrics_error"):
        print(f"metrics   (none: the /metrics message cannot be decoded: "
              f"{_clean(summary['metrics_error'])})")
    elif metrics is None:
        print("metrics   (none: no /metrics message)")
    else:
        print("metrics")
        width = min(40, max((len(_clean(k)) for k in metrics), default=0))
        for key, value in metrics.items():
            print(f"  {_clean(key):<{width}}  {_clean(_format_value(value))}")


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


def _print_check(result: dict) -> None:
    status = "ok" if result.get("ok") else \
        "FAILED (cut log: every logged row reproduced)" if result.get("prefix_ok") else "FAILED"
    print(f"check     {status}: rerun vs log, tolerance "
          f"{result.get('tolerance_rule', '')} with tol = {result.get('tolerance')}")
    first = result.get("first_difference")
    if first:
        where = " ".join(x for x in (
            f"topic {_clean(first['topic'])}" if first.get("topic") else "",
            f"field {_clean(first['field'])}" if first.get("field") else "",
            f"t = {first['t']:.6g} s" if first.get("t") is not None else "") if x)
        values = (f": log {_short(first['logged'])}, rerun {_short(first['rerun'])}"
                  if first.get("logged") is not None or first.get("rerun") is not None else "")
        print(f"  first difference  {where}{' - ' if where else ''}{_clean(first['what'])}"
              f"{values}")
    for key in ("differences", "topics_compared", "messages_compared", "rows_logged",
                "rows_rerun", "rows_compared", "max_abs_diff", "metrics_compared",
                "metrics_max_abs_diff", "run_keys_compared", "salvaged", "damaged",
                "lost_messages"):
        if key in result:
            value = result[key]
            shown = ", ".join(map(str, value)) if isinstance(value, list) else value
            print(f"  {key}  {_clean(_format_value(shown))}")
    if result.get("excepted"):
        print("  excepted (not compared)")
        for item in result["excepted"]:
            print(f"    {_clean(item)}")


def _run_actions(args: argparse.Namespace, run_log: RunLog, out: dict) -> int:
    """--plot, --animate and --check; returns 1 if the check failed."""
    import copy

    from emds_lab.replay import check_run, plot_run, replay_config

    cfg, foreign = replay_config(run_log, allow_any_target=args.allow_any_target)
    if foreign:
        print("emds-lab-replay: --allow-any-target: this log's config will instantiate code "
              "that is not emds_lab's own:", file=sys.stderr)
        for key, target in foreign:
            print(f"  {_clean(key)}: {_clean(target)}", file=sys.stderr)
    status = 0
    if args.plot is not None:
        paths = [str(p) for p in plot_run(run_log, args.plot, cfg=copy.deepcopy(cfg))]
        out["plots"] = paths
        if not args.json:
            for p in paths:
                print(f"plot      {_clean(p)}")
    if args.animate is not None:
        from emds_lab.replay.animate import animate_run

        out["animation"] = str(animate_run(run_log, args.animate, copy.deepcopy(cfg)))
        if not args.json:
            print(f"animation {_clean(out['animation'])}")
    if args.check:
        kwargs = {} if args.tolerance is None else {"tolerance": args.tolerance}
        result = _jsonable(check_run(run_log, cfg=copy.deepcopy(cfg), **kwargs))
        out["check"] = result
        if not result.get("ok"):
            status = 1
        if not args.json:
            _print_check(result)
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 check mismatch, 2 error)."""
    args = _parser().parse_args(argv)
    if args.tolerance is not None and not (math.isfinite(args.tolerance)
                                           and args.tolerance >= 0):
        print(f"emds-lab-replay: error: --tolerance must be a number >= 0, got "
              f"{args.tolerance}", file=sys.stderr)
        return 2
    acting = args.plot is not None or args.animate is not None or args.check
    want_summary = args.summary or not acting
    out: dict = {}
    status = 0
    try:
        run_log = read_run(args.path, warn=False)  # the note is printed here, once
        if run_log.salvaged and not run_log.over_budget:
            print(f"emds-lab-replay: {_clean(run_log.path)} was incomplete or damaged: "
                  f"{_clean(run_log.salvage_note)}", file=sys.stderr)
        if want_summary:
            summary = summarize(run_log)
            if args.json:
                out.update(summary)
            else:
                _print_summary(summary)
        else:
            out.update({"path": str(run_log.path), "salvaged": run_log.salvaged,
                        "damaged": run_log.damaged,
                        "recovered_messages": run_log.n_messages if run_log.salvaged else None,
                        "lost_messages": run_log.lost_messages, "problems": run_log.problems})
        if run_log.over_budget:
            if args.json:
                print(json.dumps(_jsonable(out), indent=None, allow_nan=False))
            print(f"emds-lab-replay: {_clean(run_log.path.name)}: {_clean(run_log.over_budget)}",
                  file=sys.stderr)
            return 2
        if acting:
            status = _run_actions(args, run_log, out)
    except (LogReadError, ValueError, KeyError, OSError, ImportError, RerunError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"emds-lab-replay: error: {_clean(msg)}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - a stranger's file must never give a traceback
        print(f"emds-lab-replay: error: replaying {_clean(args.path)} failed "
              f"({type(exc).__name__}: {_clean(exc)})", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(_jsonable(out), indent=None, allow_nan=False))
    return status


if __name__ == "__main__":
    raise SystemExit(main())
