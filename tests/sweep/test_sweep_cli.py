"""A real multirun through ``emds-lab -m`` (joblib, the default launcher): one run dir per
job, failure isolation, resume on a second launch, and the report of the result."""

import csv
import json
import statistics
from pathlib import Path

import pytest
import yaml

from emds_lab.log import read_run
from tests.conftest import run_cli

# 3 x 2 = 6 trials; od.A=-1 is an unstable A that LinearDS rejects while the run builds
# its parts (inside run_task, not at composition): 2 trials fail.
SWEEP = ["task=fig1a", "od.A=5,10,-1", "signal.t1=0.3,0.9", "task.duration=0.6",
         "task.plot=false", "hydra.launcher.n_jobs=2"]
RESULT_FILES = ("metrics.json", ".complete.json", "run.mcap")


def overrides_of(run_dir: Path) -> list[str]:
    return yaml.safe_load((run_dir / ".hydra" / "overrides.yaml").read_text())


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    sweep_dir = tmp_path_factory.mktemp("sweep") / "multirun"
    first = run_cli("emds_lab.cli", "-m", *SWEEP, f"hydra.sweep.dir={sweep_dir}")
    runs = sorted(p for p in sweep_dir.iterdir() if p.is_dir())
    done = [r for r in runs if (r / "metrics.json").exists()]
    before = {(r.name, f): (r / f).stat().st_mtime_ns for r in done for f in RESULT_FILES}
    contents = {(r.name, f): (r / f).read_bytes() for r in done for f in RESULT_FILES}
    second = run_cli("emds_lab.cli", "-m", *SWEEP, f"hydra.sweep.dir={sweep_dir}")
    return {"dir": sweep_dir, "first": first, "second": second, "runs": runs,
            "mtimes": before, "contents": contents}


def failed(run_dir: Path) -> bool:
    return "od.A=-1" in overrides_of(run_dir)


def test_default_launcher_is_joblib_and_every_job_has_a_run_dir(sweep):
    proc = sweep["first"]
    assert "Joblib.Parallel(n_jobs=2" in proc.stdout + proc.stderr
    assert len(sweep["runs"]) == 6
    assert len({tuple(overrides_of(r)) for r in sweep["runs"]}) == 6
    for run in sweep["runs"]:
        status = json.loads((run / ".trial.json").read_text())
        if failed(run):
            assert not (run / "metrics.json").exists()
        else:
            metrics = json.loads((run / "metrics.json").read_text())
            assert metrics["duration"] == pytest.approx(0.6)
            assert json.loads((run / ".complete.json").read_text())["wall_s"] > 0
        assert status["overrides"] == overrides_of(run)


def test_a_failing_trial_is_recorded_and_the_others_go_on(sweep):
    proc = sweep["first"]
    assert proc.returncode == 1, proc.stderr[-2000:]  # the sweep ends, then reports failure
    bad = [r for r in sweep["runs"] if failed(r)]
    good = [r for r in sweep["runs"] if not failed(r)]
    assert len(bad) == 2 and len(good) == 4
    assert all((r / "metrics.json").is_file() for r in good)
    for run in bad:
        trace = (run / "error.txt").read_text()
        assert "Traceback" in trace and "positive definite" in trace
        status = json.loads((run / ".trial.json").read_text())
        assert status["status"] == "failed" and "positive definite" in status["error"]
        logs = read_run(run).messages("/log")
        errors = [m for _, m in logs if "positive definite" in m["message"]]
        assert errors and errors[0]["level"] >= 4  # foxglove.Log ERROR
    assert "od.A=-1" in proc.stderr  # Hydra names the failed job's overrides
    assert "2 failed" in proc.stdout + proc.stderr  # the sweep summary


def test_second_launch_skips_every_complete_trial(sweep):
    second = sweep["second"]
    assert second.returncode == 1  # the two bad trials were tried again and failed again
    for run in sweep["runs"]:
        status = json.loads((run / ".trial.json").read_text())["status"]
        assert status == ("failed" if failed(run) else "skipped")
    assert len(sweep["mtimes"]) == 4 * len(RESULT_FILES)
    for (name, f), mtime in sweep["mtimes"].items():
        path = sweep["dir"] / name / f
        assert path.stat().st_mtime_ns == mtime, f"{path} was rewritten"
        assert path.read_bytes() == sweep["contents"][(name, f)]
    assert second.stdout.count('"trial": "skipped"') == 4
    assert "4 skipped" in second.stdout + second.stderr


def test_report_lists_failures_and_matches_the_runs(sweep, tmp_path):
    out = tmp_path / "report"
    proc = run_cli("emds_lab.cli.report", str(sweep["dir"]), "--out", str(out),
                   "--group-by", "od.A")
    assert proc.returncode == 0, proc.stderr
    md = (out / "report.md").read_text()
    assert "found 6 runs of 6 expected: 4 completed, 2 failed" in md
    failures = md.split("## Failed trials (2)")[1]
    rows = [line.split(" | ") for line in failures.splitlines() if "od.A=-1" in line]
    assert len(rows) == 2  # run dir | overrides | error
    assert all("od.A=-1" in r[1] and "positive definite" in r[2] for r in rows)
    assert "pooled over: signal.t1" in md
    assert (out / "box_path_length.png").stat().st_size > 5_000

    # recompute every summary number from the runs' metrics.json
    by_a: dict[str, list[dict]] = {}
    for run in sweep["runs"]:
        if not failed(run):
            a = next(o.split("=")[1] for o in overrides_of(run) if o.startswith("od.A="))
            by_a.setdefault(a, []).append(json.loads((run / "metrics.json").read_text()))
    rows = list(csv.DictReader((out / "summary.csv").open()))
    checked = 0
    for row in rows:
        if row["od.A"] == "-1":
            assert (row["runs"], row["failed"], row["n"]) == ("2", "2", "0")
            continue
        values = [m[row["metric"]] for m in by_a[row["od.A"]] if m[row["metric"]] is not None]
        assert int(row["n"]) == len(values)
        if row["kind"] == "numeric" and len(values) > 1:
            assert float(row["mean"]) == pytest.approx(statistics.mean(values), rel=1e-12)
            assert float(row["std"]) == pytest.approx(statistics.stdev(values), rel=1e-9)
            assert float(row["median"]) == pytest.approx(statistics.median(values), rel=1e-12)
            checked += 1
        if row["kind"] == "bool":
            assert float(row["rate"]) == pytest.approx(sum(values) / len(values))
            checked += 1
    assert checked >= 6
