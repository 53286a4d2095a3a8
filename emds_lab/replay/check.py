"""The verdict of ``emds-lab-replay --check``: does a rerun reproduce the log?

The rerun matches when it has as many ``/loop/state`` rows as the log, every logged field
of every row is within the tolerance (``|logged - rerun| <= tol * max(1, |rerun|)``, NaN
equal to NaN), the ``/metrics`` message is equal (numbers within the same tolerance) and
the log itself is intact. A log cut short (a killed run: fewer rows, no metrics) never
matches, but ``prefix_ok`` says whether every row it holds is reproduced. Wall-clock
timings (:func:`is_wall_clock`) cannot repeat, and the names of files the run wrote
(:data:`OUTPUT_METRICS`; the rerun writes none) are not compared; the result says so.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from emds_lab.log.encoding import encode_message
from emds_lab.log.reader import RunLog
from emds_lab.tasks.loop import Trajectory

#: Default tolerance of --check (a rerun on the same machine is bit-identical).
DEFAULT_TOLERANCE = 1e-9
STATE_FIELDS = ("t", "x", "xdot", "xdot_des", "s", "h", "attractor")
#: Metrics that name a file the run wrote (a rerun without a run directory writes none).
OUTPUT_METRICS = ("artifact",)


def is_wall_clock(key: str) -> bool:
    """Whether a logged field or metric is a wall-clock timing (``*_time_s``, ``*update_s``)."""
    return key.endswith("time_s") or key.endswith("update_s") or key == "wall_s"


def _close(a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    """Elementwise match of logged ``a`` and rerun ``b`` (NaN equals NaN)."""
    with np.errstate(invalid="ignore"):
        same = np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b))
    return same | (np.isnan(a) & np.isnan(b))


def _fields(traj: Trajectory) -> dict[str, np.ndarray]:
    out = {name: np.asarray(getattr(traj, name), dtype=float) for name in STATE_FIELDS}
    out.update({f"extra.{k}": np.asarray(v, dtype=float) for k, v in traj.extra.items()
                if not is_wall_clock(k)})
    return out


def _difference(topic: str, field: str, t: float | None, logged: Any, rerun: Any,
                what: str) -> dict[str, Any]:
    return {"topic": topic, "field": field, "t": t, "logged": logged, "rerun": rerun,
            "what": what}


def compare_states(logged: Trajectory, rerun: Trajectory, every: int, tol: float,
                   topic: str) -> dict[str, Any]:
    """Compare the logged state rows with the rerun's rows ``::every``."""
    theirs = Trajectory(**{n: getattr(rerun, n)[::every] for n in STATE_FIELDS},
                        extra={k: v[::every] for k, v in rerun.extra.items()})
    mine, other = _fields(logged), _fields(theirs)
    n_log, n_rerun = len(logged.t), len(theirs.t)
    n = min(n_log, n_rerun)
    first: tuple[int, str, Any, Any] | None = None
    by_field: dict[str, float] = {}
    # A field the rerun adds (newer code logs more) is listed, not a failure: the verdict is
    # about what the log holds. A logged field the rerun lacks fails.
    new_fields = sorted(set(other) - set(mine))
    for name in sorted(mine, key=lambda k: (k.startswith("extra."), k)):
        if name not in other:
            only = _difference(topic, name, None, None, None, "field only in the log")
            return _result(False, n_log, n_rerun, n, by_field, only, tol, sorted(mine),
                           new_fields)
        a, b = mine[name][:n], other[name][:n]
        if a.shape != b.shape:
            bad = _difference(topic, name, None, list(a.shape), list(b.shape),
                              "shapes differ")
            return _result(False, n_log, n_rerun, n, by_field, bad, tol, sorted(mine),
                           new_fields)
        if n:
            with np.errstate(invalid="ignore"):
                diff = np.nan_to_num(np.abs(a - b), nan=0.0, posinf=np.inf)
            by_field[name] = float(np.max(diff))
            rows = ~_close(a, b, tol).reshape(n, -1).all(axis=1)
            if rows.any():
                i = int(np.argmax(rows))
                if first is None or i < first[0]:
                    first = (i, name, _value(a[i]), _value(b[i]))
    difference = None
    if first is not None:
        i, name, va, vb = first
        difference = _difference(topic, name, float(logged.t[i]), va, vb,
                                 f"row {i} differs by more than the tolerance")
    elif n_log != n_rerun:
        t_missing = float((logged.t if n_log > n_rerun else theirs.t)[n])
        difference = _difference(topic, "rows", t_missing, n_log, n_rerun,
                                 f"the log has {n_log} rows, the rerun {n_rerun}")
    return _result(difference is None, n_log, n_rerun, n, by_field, difference, tol,
                   sorted(mine), new_fields)


def _value(a: np.ndarray) -> Any:
    out = a.tolist()
    if isinstance(out, float):
        return None if math.isnan(out) else out
    return [None if isinstance(v, float) and math.isnan(v) else v for v in np.ravel(a).tolist()]


def _result(ok: bool, n_log: int, n_rerun: int, n: int, by_field: dict[str, float],
            difference: dict | None, tol: float, fields: list[str],
            new_fields: list[str]) -> dict[str, Any]:
    """``max_abs_diff`` is the largest difference of the state ``x`` (as it always was);
    ``max_abs_diff_by_field`` has every compared field's."""
    return {"ok": ok, "rows_logged": n_log, "rows_rerun": n_rerun, "rows_compared": n,
            "max_abs_diff": by_field.get("x", float("nan")) if n else float("nan"),
            "max_abs_diff_by_field": by_field, "fields_compared": fields,
            "fields_only_in_rerun": new_fields, "first_difference": difference,
            "tolerance": tol}


def compare_metrics(logged: dict[str, Any] | None, rerun: dict[str, Any],
                    tol: float, topic: str = "/metrics") -> dict[str, Any]:
    """Compare the logged metrics with the rerun's (after the same JSON encoding)."""
    rerun = json.loads(encode_message(rerun))
    if logged is None:
        return {"ok": False, "metrics_compared": 0, "metrics_max_abs_diff": float("nan"),
                "first_difference": _difference(topic, "", None, None, None,
                                                "the log has no metrics message")}
    keys = sorted(k for k in logged if not is_wall_clock(k) and k not in OUTPUT_METRICS)
    new_metrics = sorted(k for k in set(rerun) - set(logged)
                         if not is_wall_clock(k) and k not in OUTPUT_METRICS)
    max_diff, first = 0.0, None
    for key in keys:  # every logged metric; one only the rerun has is listed, not compared
        a, b = logged.get(key, "<missing>"), rerun.get(key, "<missing>")
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b))
        if numeric:
            max_diff = max(max_diff, abs(float(a) - float(b)))
            same = bool(_close(np.float64(a), np.float64(b), tol))
        else:
            same = a == b
        if not same and first is None:
            first = _difference(topic, key, None, a, b, "metric differs")
    return {"ok": first is None, "metrics_compared": len(keys),
            "metrics_max_abs_diff": max_diff if keys else float("nan"),
            "metrics_only_in_rerun": new_metrics, "first_difference": first}


TOLERANCE_RULE = "|logged - rerun| <= tol * max(1, |rerun|)"


def verdict(run_log: RunLog, state: dict[str, Any] | None, metrics: dict[str, Any],
            tol: float) -> dict[str, Any]:
    """Combine the state and metric comparisons and the log's integrity into one result."""
    out: dict[str, Any] = dict(state or {})
    first = (state or {}).get("first_difference") or metrics["first_difference"]
    out.update({k: v for k, v in metrics.items() if k != "first_difference"})
    if state is None:  # a task without a loop: the metrics are all there is to compare
        out["max_abs_diff"] = metrics["metrics_max_abs_diff"]
    if first is None and run_log.damaged:
        first = _difference("", "", None, None, None,
                            f"the log is damaged ({run_log.salvage_note})")
    out["ok"] = first is None
    # A run killed before its end leaves a log with fewer rows and no metrics: the verdict
    # cannot be "reproduced", but whether the rows it holds are is worth saying.
    out["prefix_ok"] = bool(
        state is not None and state["rows_compared"] > 0
        and state["rows_logged"] < state["rows_rerun"]
        and (state.get("first_difference") or {}).get("field") == "rows"
        and metrics.get("metrics_compared") == 0)
    if out["prefix_ok"]:
        rows = state["first_difference"]
        first = _difference(
            rows["topic"], "rows", rows["t"], state["rows_logged"], state["rows_rerun"],
            f"the log ends early (no metrics: the run was cut); its {state['rows_logged']} "
            f"rows are reproduced, the rerun has {state['rows_rerun']}")
    out["first_difference"] = first
    out["salvaged"] = run_log.salvaged
    out["damaged"] = run_log.damaged
    out["recovered_messages"] = run_log.n_messages if run_log.salvaged else None
    out["lost_messages"] = run_log.lost_messages
    out["tolerance"] = tol
    out["tolerance_rule"] = TOLERANCE_RULE
    out["excluded_wall_clock"] = "fields and metrics named *time_s, *update_s"
    out["excluded_outputs"] = list(OUTPUT_METRICS)
    return out
