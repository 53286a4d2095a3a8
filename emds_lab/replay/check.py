"""The verdict of ``emds-lab-replay --check``: does a rerun reproduce everything the log records?

The rerun writes a log of its own and the two are compared record by record:

- metadata: the same record names; the ``run`` record's every key (task, seed, emds_lab
  version, format version, log level) but :data:`MACHINE_KEYS`;
- topics: the same set, each with the same schema and the same number of messages;
- messages: on every topic, message by message, the same time and the same fields at every
  level (a field only one of them has is a difference), strings and booleans equal,
  numbers within the tolerance (:data:`TOLERANCE_RULE`; a NaN is logged as null and equals
  null); the metrics message is one of them, so every metric key of either run counts.

Excepted, and listed in the result (``excepted``): wall-clock timings (:func:`is_wall_clock`,
on any topic), which cannot repeat; in ``foxglove.Log`` lines the source file's path, the
directories of absolute paths in the text (the checkout and the run directory differ) and
the numbers after wall-clock keys in the text (a task may log its metrics), and the lines
of the live view (:data:`LIVE_VIEW_LOGGER`: whether Foxglove was connected); the
run record's :data:`MACHINE_KEYS`. A log cut short (a killed run: fewer messages, no
metrics) never matches, but ``prefix_ok`` says whether every message it holds is reproduced.
"""

from __future__ import annotations

import math
import re
from typing import Any

from emds_lab.log.foxglove import unpack_point_cloud
from emds_lab.log.reader import RunLog

#: Default tolerance of --check (a rerun on the same machine is bit-identical).
DEFAULT_TOLERANCE = 1e-9
TOLERANCE_RULE = "|logged - rerun| <= tol * max(1, |rerun|)"
STATE_TOPIC = "/loop/state"
METRICS_TOPIC = "/metrics"
#: Keys of the ``run`` record that describe the checkout and the machine, not the run.
MACHINE_KEYS = ("git_commit", "numerics")
#: The logger of the live view's own lines (waiting for Foxglove to connect).
LIVE_VIEW_LOGGER = "emds_lab.log.writer"
#: The metadata records a log of this format holds, each once.
METADATA_RECORDS = ("config", "run")

_ABS_DIR = re.compile(r"(?<![\w.~-])/(?:[^\s/'\"]+/)+")
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_WALL_CLOCK_VALUE = re.compile(r"""(\b\w*(?:time_s|update_s|wall_s)\b['"]?\s*[:=]\s*)""" + _NUMBER)


class LogCompareError(ValueError):
    """The log cannot be compared in full with a rerun (the message says why)."""


def is_wall_clock(key: str) -> bool:
    """Whether a logged field or metric is a wall-clock timing (``*time_s``, ``*update_s``,
    ``wall_s``)."""
    return key.endswith("time_s") or key.endswith("update_s") or key == "wall_s"


def check_metadata_names(run_log: RunLog) -> None:
    """Refuse a log with a metadata record of the same name twice (which one would count?).

    Raises
    ------
    LogCompareError
        Naming the repeated record.
    """
    seen: set[str] = set()
    for name in run_log.metadata_names:
        if name in seen:
            raise LogCompareError(f"{run_log.path}: the metadata record {name!r} appears more "
                                  "than once; a log holds one of each")
        seen.add(name)


def _difference(kind: str, topic: str, field: str, t: float | None, logged: Any, rerun: Any,
                what: str) -> dict[str, Any]:
    return {"kind": kind, "topic": topic, "field": field, "t": t, "logged": logged,
            "rerun": rerun, "what": what}


def _numeric(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numeric_list(v: Any) -> bool:
    return isinstance(v, list) and all(x is None or _numeric(x) for x in v)


class _Comparer:
    """Field-by-field comparison of two decoded messages within a tolerance."""

    def __init__(self, tol: float) -> None:
        self.tol = tol
        self.excepted: set[str] = set()
        self.max_diff: dict[tuple[str, str], float] = {}

    def close(self, a: float, b: float) -> bool:
        """Whether logged ``a`` matches rerun ``b`` (:data:`TOLERANCE_RULE`)."""
        return abs(a - b) <= self.tol * max(1.0, abs(b))

    def _note(self, topic: str, field: str, diff: float) -> None:
        key = (topic, field)
        self.max_diff[key] = max(diff, self.max_diff.get(key, diff))

    def value(self, topic: str, path: str, a: Any, b: Any) -> tuple[str, Any, Any, str] | None:
        """The first difference of logged ``a`` and rerun ``b`` at ``path``, or None:
        ``(field, logged, rerun, what)``."""
        if isinstance(a, dict) and isinstance(b, dict):
            return self.mapping(topic, path, a, b)
        if _numeric_list(a) and _numeric_list(b):
            if len(a) != len(b):
                return path, a, b, f"{len(a)} numbers in the log, {len(b)} in the rerun"
            same = True
            for x, y in zip(a, b):
                if x is None or y is None:
                    same = same and x is None and y is None
                    continue
                self._note(topic, path, abs(x - y))
                same = same and self.close(x, y)
            return None if same else (path, a, b, "differs by more than the tolerance")
        if isinstance(a, list) and isinstance(b, list):
            if len(a) != len(b):
                return path, len(a), len(b), "lists of different lengths"
            for i, (x, y) in enumerate(zip(a, b)):
                found = self.value(topic, f"{path}[{i}]", x, y)
                if found is not None:
                    return found
            return None
        if _numeric(a) and _numeric(b):
            self._note(topic, path, abs(a - b))
            return None if self.close(a, b) else (path, a, b,
                                                   "differs by more than the tolerance")
        if type(a) is type(b) and isinstance(a, (str, bool, type(None))):
            return None if a == b else (path, a, b, "differs")
        if isinstance(a, (dict, list, str, bool, int, float, type(None))) and \
                isinstance(b, (dict, list, str, bool, int, float, type(None))):
            return path, a, b, f"a {type(a).__name__} in the log, a {type(b).__name__} " \
                               "in the rerun"
        raise LogCompareError(f"{topic} field {path}: a {type(a).__name__} value cannot be "
                              "compared")

    def mapping(self, topic: str, path: str, a: dict, b: dict
                ) -> tuple[str, Any, Any, str] | None:
        for key in [*a, *(k for k in b if k not in a)]:
            field = f"{path}.{key}" if path else str(key)
            if is_wall_clock(str(key)):
                self.excepted.add(f"{topic} {field}")
                continue
            if key not in b:
                return field, a[key], None, "field only in the log"
            if key not in a:
                return field, None, b[key], "field only in the rerun"
            found = self.value(topic, field, a[key], b[key])
            if found is not None:
                return found
        return None


def _prepared(schema: str, topic: str, messages: list[tuple[float, dict]],
              excepted: set[str]) -> list[tuple[float, dict]]:
    """The messages as compared: log lines without their environment, point clouds unpacked."""
    if schema == "foxglove.Log":
        out = []
        for t, m in messages:
            if m.get("name") == LIVE_VIEW_LOGGER:
                excepted.add(f"{topic} lines of {LIVE_VIEW_LOGGER}")
                continue
            m = dict(m)
            if "file" in m:
                m.pop("file")
                excepted.add(f"{topic} file")
            text = m.get("message")
            if isinstance(text, str):
                if _ABS_DIR.search(text):
                    text = _ABS_DIR.sub("<dir>/", text)
                    excepted.add(f"{topic} message: directories of absolute paths")
                if _WALL_CLOCK_VALUE.search(text):
                    text = _WALL_CLOCK_VALUE.sub(r"\1<wall clock>", text)
                    excepted.add(f"{topic} message: values of wall-clock keys")
                m["message"] = text
            out.append((t, m))
        return out
    if schema == "foxglove.PointCloud":
        out = []
        for t, m in messages:
            try:
                points = unpack_point_cloud(m).ravel().tolist()
            except (KeyError, TypeError, ValueError):
                raise LogCompareError(f"{topic}: a point cloud at t = {t:.6g} s cannot be "
                                      "unpacked") from None
            out.append((t, {**m, "data": points}))
        return out
    return messages


def _compare_topic(comparer: _Comparer, topic: str, schema: str, logged: list, rerun: list,
                   out: list[dict]) -> int:
    """Compare one topic's messages; append its differences to ``out``; returns how many
    messages were compared."""
    logged = _prepared(schema, topic, logged, comparer.excepted)
    rerun = _prepared(schema, topic, rerun, comparer.excepted)
    n = min(len(logged), len(rerun))
    for i in range(n):
        (ta, a), (tb, b) = logged[i], rerun[i]
        if not comparer.close(ta, tb):
            out.append(_difference("content", topic, "t", ta, ta, tb,
                                   f"message {i} has another time"))
            break
        found = comparer.value(topic, "", a, b)
        if found is not None:
            field, va, vb, what = found
            out.append(_difference("content", topic, field, ta, va, vb, f"message {i}: {what}"))
            break
    if len(logged) != len(rerun):
        longer = logged if len(logged) > len(rerun) else rerun
        out.append(_difference("shorter" if len(logged) < len(rerun) else "longer", topic,
                               "rows", longer[n][0], len(logged), len(rerun),
                               f"the log has {len(logged)} messages, the rerun {len(rerun)}"))
    return n


def _compare_metadata(logged: RunLog, rerun: RunLog, excepted: set[str],
                      out: list[dict]) -> list[str]:
    """Compare the metadata records; returns the ``run`` keys compared."""
    names_a, names_b = sorted(logged.metadata), sorted(rerun.metadata)
    if names_a != names_b:
        out.append(_difference("metadata", "", "metadata", None, names_a, names_b,
                               "the logs hold other metadata records"))
    excepted.add("metadata config (the rerun's input, read from the log)")
    run_a, run_b = logged.metadata.get("run", {}), rerun.metadata.get("run", {})
    compared = []
    for key in [*run_a, *(k for k in run_b if k not in run_a)]:
        if key in MACHINE_KEYS:
            excepted.add(f"metadata run.{key}")
            continue
        compared.append(key)
        if run_a.get(key) != run_b.get(key):
            out.append(_difference("metadata", "", f"run.{key}", None, run_a.get(key),
                                   run_b.get(key), "the run record differs"))
    return compared


def compare_logs(logged: RunLog, rerun: RunLog, tol: float = DEFAULT_TOLERANCE
                 ) -> dict[str, Any]:
    """Compare a log with the log of its rerun: the verdict of ``--check``.

    Parameters
    ----------
    logged, rerun : RunLog
        The log checked and the rerun's log.
    tol : float
        Numbers match when ``|logged - rerun| <= tol * max(1, |rerun|)``.

    Returns
    -------
    dict
        ``ok`` (True only if nothing differs and the log is intact), ``first_difference``
        (``{"kind", "topic", "field", "t", "logged", "rerun", "what"}`` or None: metadata
        and topic differences first, then the earliest in time), ``differences`` (how many
        topics or records differ), ``topics_compared``, ``messages_compared``,
        ``rows_logged`` / ``rows_rerun`` / ``rows_compared`` (of ``/loop/state``),
        ``max_abs_diff`` (of its ``x``; of the metrics without a loop),
        ``max_abs_diff_by_field``, ``metrics_compared``, ``metrics_max_abs_diff``,
        ``run_keys_compared``, ``excepted`` (what was not compared, and why),
        ``prefix_ok``, ``salvaged``, ``damaged``, ``recovered_messages``, ``lost_messages``,
        ``tolerance``, ``tolerance_rule``.

    Raises
    ------
    LogCompareError
        A message cannot be compared (e.g. a point cloud that cannot be unpacked).
    LogReadError
        A message of either log cannot be decoded.
    """
    comparer = _Comparer(tol)
    differences: list[dict] = []
    run_keys = _compare_metadata(logged, rerun, comparer.excepted, differences)
    topics_a, topics_b = logged.topics(), rerun.topics()
    counts = {}
    for topic in sorted(set(topics_a) | set(topics_b)):
        if topic not in topics_b:
            differences.append(_difference("topic_only_in_log", topic, "", None,
                                           topics_a[topic]["count"], None,
                                           "topic only in the log"))
            continue
        if topic not in topics_a:
            differences.append(_difference("topic_only_in_rerun", topic, "", None, None,
                                           topics_b[topic]["count"],
                                           "topic only in the rerun"))
            continue
        schema_a, schema_b = topics_a[topic]["schema"], topics_b[topic]["schema"]
        if schema_a != schema_b:
            differences.append(_difference("schema", topic, "", None, schema_a, schema_b,
                                           "the topic has another schema"))
            continue
        counts[topic] = _compare_topic(comparer, topic, schema_a, logged.messages(topic),
                                       rerun.messages(topic), differences)
    return _verdict(logged, rerun, comparer, differences, counts, run_keys, tol)


def _verdict(logged: RunLog, rerun: RunLog, comparer: _Comparer, differences: list[dict],
             counts: dict[str, int], run_keys: list[str], tol: float) -> dict[str, Any]:
    """The result of :func:`compare_logs` from the differences found."""
    topics_a, topics_b = logged.topics(), rerun.topics()

    def count(topics: dict, topic: str) -> int:
        return topics.get(topic, {}).get("count", 0)

    by_field = {field: diff for (topic, field), diff in comparer.max_diff.items()
                if topic == STATE_TOPIC}
    metrics_diff = [diff for (topic, _), diff in comparer.max_diff.items()
                    if topic == METRICS_TOPIC]
    metric_keys: set[str] = set()
    if counts.get(METRICS_TOPIC):
        for run_log in (logged, rerun):
            metric_keys.update(k for k in run_log.messages(METRICS_TOPIC)[-1][1]
                               if not is_wall_clock(k))
    # a cut log (a killed run): shorter topics or topics not reached, no metrics, and every
    # message it holds reproduced
    prefix_ok = bool(differences) and not count(topics_a, METRICS_TOPIC) and all(
        d["kind"] in ("shorter", "topic_only_in_rerun") for d in differences) \
        and sum(counts.values()) > 0
    ordered = sorted(differences, key=lambda d: (d["t"] is not None, d["t"] or 0.0))
    first = ordered[0] if ordered else None
    if first is None and logged.damaged:
        first = _difference("damaged", "", "", None, None, None,
                            "the log is damaged: what could be read is reproduced, "
                            "what was lost cannot be")
    if prefix_ok:
        rows = next((d for d in ordered if d["kind"] == "shorter"), ordered[0])
        first = _difference(
            "cut", rows["topic"], "rows", rows["t"], rows["logged"], rows["rerun"],
            f"the log ends early (no metrics: the run was cut); its "
            f"{sum(counts.values())} messages are reproduced, the rerun has "
            f"{sum(t['count'] for t in topics_b.values())}")
    has_state = STATE_TOPIC in counts
    return {
        "ok": first is None,
        "first_difference": first,
        "differences": len(differences),
        "topics_compared": sorted(counts),
        "messages_compared": sum(counts.values()),
        "rows_logged": count(topics_a, STATE_TOPIC),
        "rows_rerun": count(topics_b, STATE_TOPIC),
        "rows_compared": counts.get(STATE_TOPIC, 0),
        "max_abs_diff": (by_field.get("x", math.nan) if has_state
                         else max(metrics_diff, default=math.nan)),
        "max_abs_diff_by_field": by_field,
        "metrics_compared": len(metric_keys),
        "metrics_max_abs_diff": max(metrics_diff, default=math.nan),
        "run_keys_compared": run_keys,
        "excepted": sorted(comparer.excepted),
        "prefix_ok": prefix_ok,
        "salvaged": logged.salvaged,
        "damaged": logged.damaged,
        "recovered_messages": logged.n_messages if logged.salvaged else None,
        "lost_messages": logged.lost_messages,
        "tolerance": tol,
        "tolerance_rule": TOLERANCE_RULE,
    }


__all__ = ["DEFAULT_TOLERANCE", "LogCompareError", "MACHINE_KEYS", "TOLERANCE_RULE",
           "check_metadata_names", "compare_logs", "is_wall_clock"]
