"""emds-lab-results: the results page from a study's runs (here, runs written by hand)."""

import csv
import json

import numpy as np
import yaml

from emds_lab.cli.results import main


def _run(root, k, overrides, metrics):
    d = root / f"{k}_run"
    (d / ".hydra").mkdir(parents=True)
    (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    (d / "metrics.json").write_text(json.dumps(metrics))


def test_exp1_section_tables_tests_and_flags(tmp_path):
    sweep = tmp_path / "runs" / "exp1_mode_0_8"
    rng = np.random.default_rng(0)
    k = 0
    for obj in ("cylinder", "cross", "drill"):
        for cond, scale in (("lmds", 1.0), ("emds", 0.5)):
            for seed in range(8):
                est = float(scale * (8 + rng.uniform(-1, 1)))
                m = {"time_to_estimate": est, "time_to_estimate_first": est - 0.1,
                     "estimated_at_start": seed == 0 and cond == "emds",
                     "time_to_reach": est + 1.0, "grasped": seed != 7 or cond == "emds",
                     "failure": None if (seed != 7 or cond == "emds") else "blocked",
                     "duration": 30.0}
                _run(sweep, k, [f"object={obj}", f"condition={cond}", f"seed={seed}"], m)
                k += 1
    (sweep / "COMMIT").write_text("abc123\n")
    docs = tmp_path / "docs"
    code = main(["exp1", "--seeds", "0:8", "--estimate", "mode", "--no-run", "--runs",
                 str(tmp_path / "runs"), "--docs", str(docs)])
    assert code == 0
    page = (docs / "results.md").read_text()
    assert "commit `abc123`" in page and "Seeds 0:8 (development)" in page
    # EMDS: 8 trials, one flagged (prior within the tolerance) and left out of the times
    assert "| cylinder | EMDS | 8 | 1 |" in page and "(n 7)" in page
    assert "| cylinder | LMDS | 8 | 0 |" in page and "7/8 | blocked 1 |" in page
    # EMDS/LMDS ~ 0.5 and a clear Mann-Whitney p
    row = next(ln for ln in page.splitlines() if ln.startswith("| cylinder | 0."))
    ratio, p = row.split("|")[2:4]
    assert 0.4 < float(ratio) < 0.6 and float(p) < 0.01
    assert (docs / "exp1_mode_box.png").stat().st_size > 10_000
    assert "14.7 +- 6.2 s" in page  # the paper's numbers beside
    # every trial's row, sorted by object, condition and seed
    rows = list(csv.DictReader((docs / "results" / "exp1_mode_trials.csv").open()))
    assert len(rows) == 48 and "exp1_mode_trials.csv" in page
    assert [(r["object"], r["condition"], r["seed"]) for r in rows[:2]] == [
        ("cross", "emds", "0"), ("cross", "emds", "1")]
    lmds7 = next(r for r in rows if r["object"] == "cylinder" and r["condition"] == "lmds"
                 and r["seed"] == "7")
    assert lmds7["failure"] == "blocked" and lmds7["grasped"] == "False"


def _runs(times, duration=30.0):
    from pathlib import Path

    from emds_lab.sweep.runs import Run

    return [Run(Path(f"run{k}"), {}, "completed", {"time_to_reach": t, "duration": duration})
            for k, t in enumerate(times)]


def test_restricted_mean_counts_a_trial_that_never_got_there_at_30_s():
    from emds_lab.experiments.statistics import restricted_mean

    # the mean over arrivals (2 s) hides the trial that never arrived; 30 s stands in for it
    assert restricted_mean(_runs([1.0, 3.0, None]), "time_to_reach") == (1.0 + 3.0 + 30.0) / 3
    assert restricted_mean(_runs([1.0, 45.0]), "time_to_reach") == (1.0 + 30.0) / 2
    assert restricted_mean([], "time_to_reach") is None


def test_a_trial_stopped_early_without_arriving_is_flagged(caplog):
    from emds_lab.experiments.statistics import restricted_mean

    with caplog.at_level("WARNING"):
        assert restricted_mean(_runs([None, 2.0], duration=9.0), "time_to_reach") == 16.0
    assert "1 run(s) stopped before 30 s without a time_to_reach (e.g. run0)" in caplog.text


def test_restricted_means_reach_the_page(tmp_path):
    sweep = tmp_path / "runs" / "exp1_mode_0_4"
    k = 0
    for cond, reach in (("lmds", [10.0, 12.0, None, None]), ("emds", [5.0, 6.0, 7.0, None])):
        for seed, t in enumerate(reach):
            m = {"time_to_estimate": 4.0, "time_to_estimate_first": 4.0,
                 "estimated_at_start": False, "time_to_reach": t, "grasped": True,
                 "failure": None, "duration": 30.0}
            _run(sweep, k, ["object=drill", f"condition={cond}", f"seed={seed}"], m)
            k += 1
    docs = tmp_path / "docs"
    assert main(["exp1", "--seeds", "0:4", "--estimate", "mode", "--no-run", "--runs",
                 str(tmp_path / "runs"), "--docs", str(docs)]) == 0
    page = (docs / "results.md").read_text()
    # arrivals only: 6.00 / 11.00 = 0.55; restricted: 12.00 / 20.50 = 0.59
    assert "| drill | 1.00 | 1.000 | 0.55 |" in page
    assert "| drill | 4.00 / 4.00 | 1.00 | 12.00 / 20.50 | 0.59 |" in page


def test_bad_seed_range_is_a_clear_error(capsys):
    assert main(["exp1", "--seeds", "10:5", "--no-run"]) == 2
    assert "--seeds '10:5'" in capsys.readouterr().err


def test_the_page_names_the_floating_point_code_paths_the_logs_record(tmp_path):
    from emds_lab.experiments.study import numerics_of
    from emds_lab.log.writer import RunLogger
    from emds_lab.sweep.runs import Run

    runs = []
    for k, pinned in enumerate((True, True, False)):
        d = tmp_path / f"run{k}"
        d.mkdir()
        with RunLogger(d / "run.mcap") as log:
            log.add_metadata("run", {"seed": str(k), "numerics": json.dumps(
                {"openblas_core": ["Haswell"], "numpy_simd": ["X86_V3"], "pinned": pinned})})
        runs.append(Run(d, {}, "completed", {}))
    assert numerics_of(runs[:2]) == "OpenBLAS Haswell, numpy SIMD X86_V3 (pinned)"
    # runs that disagree are all named; runs without a log name nothing
    assert numerics_of(runs) == ("OpenBLAS Haswell, numpy SIMD X86_V3 (pinned); "
                                 "OpenBLAS Haswell, numpy SIMD X86_V3 (not pinned)")
    assert numerics_of([Run(tmp_path / "none", {}, "completed", {})]) is None


def test_the_commit_is_dirty_for_code_changes_not_for_the_page_itself(tmp_path):
    import subprocess

    from emds_lab.experiments.study import git_commit

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "results.md").write_text("old page\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    head = git_commit(tmp_path)
    assert len(head) == 12 and "+dirty" not in head
    # the command rewrites its own page: still the same code
    (tmp_path / "docs" / "results.md").write_text("new page\n")
    assert git_commit(tmp_path) == head
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_commit(tmp_path) == head + "+dirty"


def test_a_crafted_metrics_file_is_one_clear_error(tmp_path, capsys):
    sweep = tmp_path / "runs" / "exp1_mode_0_2"
    for k, (cond, reach) in enumerate((("emds", 5.0), ("lmds", "fast"), ("emds", float("nan")))):
        m = {"time_to_estimate": 4.0, "time_to_estimate_first": 4.0,
             "estimated_at_start": False, "time_to_reach": reach, "grasped": True,
             "failure": None, "duration": 30.0}
        _run(sweep, k, ["object=drill", f"condition={cond}", f"seed={k}"], m)
        args = ["exp1", "--seeds", "0:2", "--estimate", "mode", "--no-run", "--runs",
                str(tmp_path / "runs"), "--docs", str(tmp_path / "docs")]
        if k == 1:
            assert main(args) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and "1_run/metrics.json: time_to_reach='fast'" in err[0]
            (sweep / "1_run" / "metrics.json").unlink()
    assert main(args) == 2
    assert "time_to_reach=nan; expected a finite number or null" in capsys.readouterr().err


def test_ctrl_c_is_one_line_and_exit_130(tmp_path, capsys, monkeypatch):
    from emds_lab.experiments import study

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(study, "run_study", interrupted)
    assert main(["exp1", "--seeds", "0:1", "--estimate", "mode", "--runs",
                 str(tmp_path / "runs"), "--docs", str(tmp_path / "docs")]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["emds-lab-results: interrupted; the same command resumes (completed "
                   "trials are kept)"]
