"""The sweep report on sweep directories laid out as emds-lab -m writes them.

The runs here are written directly (overrides.yaml + metrics.json, the report's whole
input) so that the numbers are known; tests/sweep/test_sweep_cli.py reports a real sweep.
"""

import csv
import json

import numpy as np
import pytest
import yaml
from scipy import stats

from emds_lab.cli.report import main as report_main
from emds_lab.sweep.preset import Reference, ReferenceValue, load_preset
from emds_lab.sweep.report import analyse, write_report
from emds_lab.sweep.stats import holm


def write_run(sweep, num, overrides, metrics=None, error=None):
    name = f"{num}_" + ",".join(sorted(overrides))
    run = sweep / name
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    (run / ".hydra" / "config.yaml").write_text(yaml.safe_dump({"task": {"name": "toy"}}))
    if metrics is not None:
        (run / "metrics.json").write_text(json.dumps(metrics))
    if error is not None:
        (run / "error.txt").write_text(f"Traceback (most recent call last):\n  ...\n{error}\n")
    return run


def write_multirun(sweep, task_overrides):
    (sweep / "multirun.yaml").write_text(yaml.safe_dump({"hydra": {
        "sweeper": {"_target_": "hydra._internal.core_plugins.basic_sweeper.BasicSweeper",
                    "max_batch_size": None, "params": None},
        "overrides": {"task": task_overrides, "hydra": []}}}))


@pytest.fixture
def study(tmp_path):
    """2 objects x 2 conditions x 8 seeds; emds is faster and succeeds more often; one
    trial failed, one never finished; the multirun asked for 2 x 2 x 9 = 36 trials."""
    rng = np.random.default_rng(7)
    sweep = tmp_path / "study"
    values = {}
    num = 0
    for obj in ("cube", "cross"):
        for cond in ("emds", "lmds"):
            for seed in range(8):
                t = float(rng.normal(10.0 if cond == "emds" else 14.0, 1.0))
                ok = bool(rng.random() < (0.9 if cond == "emds" else 0.3))
                values.setdefault((obj, cond), []).append((t, ok))
                write_run(sweep, num, [f"object={obj}", f"condition={cond}", f"seed={seed}"],
                          {"time": t, "success": ok, "label": "x", "reached": None if not ok
                           else t})
                num += 1
    write_run(sweep, num, ["object=cube", "condition=lmds", "seed=8"], error="RuntimeError: boom")
    write_run(sweep, num + 1, ["object=cross", "condition=emds", "seed=8"])  # killed
    write_multirun(sweep, ["object=cube,cross", "condition=emds,lmds", "seed=range(9)"])
    return sweep, values


def test_groups_summaries_and_tests_match_direct_computation(study):
    sweep, values = study
    rep = analyse([sweep])
    assert rep.keys == ["object", "condition"] and rep.contrast == "condition"
    assert rep.kinds == {"time": "numeric", "success": "bool", "reached": "numeric"}
    for (obj, cond), rows in values.items():
        t = np.array([r[0] for r in rows])
        s = rep.summaries[(obj, cond)]["time"]
        assert s.n == 8 and s.mean == pytest.approx(t.mean()) and s.std == pytest.approx(
            t.std(ddof=1)) and s.median == pytest.approx(np.median(t))
        ok = [r[1] for r in rows]
        assert rep.summaries[(obj, cond)]["success"].rate == pytest.approx(np.mean(ok))
        reached = rep.summaries[(obj, cond)]["reached"]
        assert reached.n == sum(ok) and reached.n_missing == 8 - sum(ok)
    tests = {(t.stratum["object"], t.metric): t for t in rep.tests}
    assert len(rep.tests) == 6  # 2 objects x 3 metrics, emds vs lmds
    for obj in ("cube", "cross"):
        a = [r[0] for r in values[(obj, "emds")]]
        b = [r[0] for r in values[(obj, "lmds")]]
        t = tests[(obj, "time")]
        assert (t.a, t.b, t.test) == ("emds", "lmds", "mann-whitney-u")
        assert t.p == pytest.approx(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)
        assert t.p < 0.01  # 4 standard deviations apart
    assert [t.p_holm for t in rep.tests] == pytest.approx(holm([t.p for t in rep.tests]))
    counts = {s: rep.count(s) for s in ("completed", "failed", "incomplete")}
    assert counts == {"completed": 32, "failed": 1, "incomplete": 1}


def test_report_files_say_what_was_found_and_list_failures(study, tmp_path):
    sweep, values = study
    out = tmp_path / "out"
    assert report_main([str(sweep), "--out", str(out)]) == 0
    md = (out / "report.md").read_text()
    assert "found 34 runs of 36 expected: 32 completed, 1 failed, 1 incomplete" in md
    assert "RuntimeError: boom" in md and "object=cube condition=lmds seed=8" in md
    assert "## Incomplete trials (1)" in md and "object=cross condition=emds seed=8" in md
    assert "label" not in md  # strings are not metrics
    rows = list(csv.DictReader((out / "summary.csv").open()))
    row = next(r for r in rows if (r["object"], r["condition"], r["metric"])
               == ("cross", "lmds", "time"))
    assert float(row["mean"]) == pytest.approx(np.mean([r[0] for r in values[("cross", "lmds")]]))
    assert (row["runs"], row["completed"], row["failed"]) == ("8", "8", "0")
    assert (out / "box_time.png").stat().st_size > 5_000
    assert (out / "success_rates.png").stat().st_size > 5_000
    tests = list(csv.DictReader((out / "tests.csv").open()))
    assert len(tests) == 6 and {t["contrast"] for t in tests} == {"condition"}


def test_reference_values_from_yaml_appear_beside_ours(study, tmp_path):
    sweep, _ = study
    ref = tmp_path / "paper.yaml"
    ref.write_text(yaml.safe_dump({"label": "paper", "values": [
        {"match": {"condition": "emds", "object": "cube"}, "metric": "success", "value": 0.96},
        {"match": {"condition": "lmds"}, "metric": "success", "value": 0.5}]}))
    out = tmp_path / "out"
    assert report_main([str(sweep), "--out", str(out), "--reference", str(ref),
                        "--metrics", "success", "--no-plots"]) == 0
    md = (out / "report.md").read_text()
    assert "paper: emds" in md and "0.96" in md
    rows = {(r["object"], r["condition"]): r["reference"]
            for r in csv.DictReader((out / "summary.csv").open())}
    assert rows == {("cube", "emds"): "0.96", ("cube", "lmds"): "0.5", ("cross", "emds"): "",
                    ("cross", "lmds"): "0.5"}
    assert not (out / "box_time.png").exists()


def test_compare_two_sweeps_tests_between_them(study, tmp_path):
    sweep, values = study
    other = tmp_path / "other"
    for i, seed in enumerate(range(6)):
        write_run(other, i, ["object=cube", "condition=emds", f"seed={seed}"],
                  {"time": 20.0 + seed, "success": True})
    rep = analyse([sweep, other], labels=["before", "after"])
    assert rep.contrast == "sweep" and rep.keys[0] == "sweep"
    t = next(t for t in rep.tests if t.metric == "time"
             and t.stratum == {"object": "cube", "condition": "emds"})
    assert (t.a, t.b, t.n_a, t.n_b) == ("before", "after", 8, 6) and t.p < 0.01
    assert not [t for t in rep.tests if t.stratum.get("object") == "cross"]  # nothing to compare
    paths = write_report(rep, tmp_path / "cmp", plots=False)
    md = paths[0].read_text()
    assert "(**before**): found 34 runs" in md and "(**after**): found 6 runs" in md


def test_group_by_pools_and_bad_keys_are_named(study):
    sweep, values = study
    rep = analyse([sweep], group_by=["condition"])
    assert rep.keys == ["condition"] and "pooled over: object" in rep.notes
    pooled = [r[0] for k, rows in values.items() if k[1] == "emds" for r in rows]
    assert rep.summaries[("emds",)]["time"].mean == pytest.approx(np.mean(pooled))
    with pytest.raises(ValueError, match="colour.*varying keys: object, condition"):
        analyse([sweep], group_by=["colour"])


def test_presets_are_validated_with_the_file_named(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("metrics: time\n")
    with pytest.raises(ValueError, match="bad.yaml.*'metrics' must be a list"):
        load_preset(bad)
    bad.write_text("reference: {values: [{metric: success, value: high}]}\n")
    with pytest.raises(ValueError, match=r"reference.values\[0\]"):
        load_preset(bad)
    ref = Reference("paper", (ReferenceValue({"condition": "emds"}, "success", 0.9),))
    assert ref.lookup({"condition": "emds", "object": "cube"}, "success") == 0.9
    assert ref.lookup({"condition": "lmds"}, "success") is None


def test_no_runs_is_an_error_naming_the_directory(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert report_main([str(tmp_path / "empty")]) == 2
    assert "no runs" in capsys.readouterr().err


def test_holm_adjustment():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([]) == []


def test_a_preset_registered_for_the_task_is_used_by_default(study, monkeypatch):
    from emds_lab.sweep import preset as presets

    sweep, _ = study
    monkeypatch.setitem(presets.PRESETS, "toy", presets.ReportPreset(
        title="Toy study", metrics=["time"], contrast="object"))
    rep = analyse([sweep])
    assert rep.title == "Toy study" and rep.kinds == {"time": "numeric"}
    assert rep.contrast == "object" and "report preset: toy" in rep.notes
    assert {(t.a, t.b) for t in rep.tests} == {("cube", "cross")}


def test_every_shipped_preset_in_conf_report_is_valid():
    from emds_lab.sweep.preset import PRESET_DIR, find_preset

    for path in sorted(PRESET_DIR.glob("*.yaml")):
        preset = find_preset(path.stem)
        assert preset is not None and preset == load_preset(path)


def test_a_full_preset_given_as_reference_brings_its_metrics_and_contrast(study, tmp_path):
    sweep, _ = study
    ref = tmp_path / "preset.yaml"
    ref.write_text(yaml.safe_dump({"title": "Toy", "metrics": ["success"], "contrast": "object",
                                   "reference": {"label": "paper", "values": [
                                       {"match": {}, "metric": "success", "value": 0.7}]}}))
    out = tmp_path / "out"
    assert report_main([str(sweep), "--out", str(out), "--reference", str(ref),
                        "--no-plots"]) == 0
    md = (out / "report.md").read_text()
    assert md.startswith("# Toy") and "## success" in md and "## time" not in md
    assert "tests between values of `object`" in md and "| paper: cube | paper: cross |" in md
    assert {r["reference"] for r in csv.DictReader((out / "summary.csv").open())} == {"0.7"}


def test_groups_of_identical_runs_get_no_p_value(tmp_path):
    """A task that ignores the seed gives the same value in every run of a group: the rank
    test of such groups would report a small p from copies of one trial. The report names
    the group without variance and gives no p-value; a varying metric is still tested."""
    sweep = tmp_path / "fig1a"
    num = 0
    for cond, value in (("emds", 3.0), ("lmds", 4.0)):
        for seed in range(5):
            write_run(sweep, num, [f"condition={cond}", f"seed={seed}"],
                      {"time": value, "spread": value + 0.1 * seed * (1 + (cond == "lmds"))})
            num += 1
    assert stats.mannwhitneyu([3.0] * 5, [4.0] * 5).pvalue < 0.05  # what would be reported
    rep = analyse([sweep])
    flat = next(t for t in rep.tests if t.metric == "time")
    assert flat.p is None and flat.p_holm is None and flat.statistic is None
    assert "no variance in emds (5 runs, all 3)" in flat.note
    assert "lmds (5 runs, all 4)" in flat.note
    varying = next(t for t in rep.tests if t.metric == "spread")
    assert varying.p is not None and varying.note == ""
    assert varying.p_holm == pytest.approx(varying.p)  # Holm over the tested ones only
    out = tmp_path / "out"
    write_report(rep, out, plots=False)
    md = (out / "report.md").read_text()
    assert "1 of them without a p-value" in md and "no variance in emds" in md
    row = next(r for r in csv.DictReader((out / "tests.csv").open()) if r["metric"] == "time")
    assert row["p"] == "" and row["p_holm"] == "" and "identical runs" in row["note"]


def test_one_group_without_variance_is_enough_to_withhold_the_p_value(tmp_path):
    sweep = tmp_path / "s"
    for i, (cond, value) in enumerate([("a", 1.0)] * 4 + [("b", v) for v in (2.0, 2.5, 3.0)]):
        write_run(sweep, i, [f"condition={cond}", f"seed={i}"], {"time": value})
    (t,) = analyse([sweep]).tests
    assert t.p is None and t.note.startswith("no variance in a (4 runs, all 1)")
    assert " b " not in t.note
