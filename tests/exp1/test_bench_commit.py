"""The commit benchmark: what the belief forecasts for a grasp at the moment the hand closes."""

import numpy as np
import pytest

from emds_lab.bench.commit import (
    best_mass_within,
    check_against,
    mass_within,
    read_belief,
    summarise,
)
from emds_lab.cli.bench import main as bench_main


def test_mass_within_counts_normalised_weight_inside_the_disc():
    points = np.array([[0.0, 0.0], [0.02, 0.0], [0.05, 0.0], [0.0, -0.031]])
    weights = np.array([1.0, 1.0, 2.0, 4.0])
    assert mass_within(points, weights, [0.0, 0.0], 0.035) == pytest.approx(6 / 8)
    assert mass_within(points, weights, [0.05, 0.0], 0.035) == pytest.approx(3 / 8)
    assert mass_within(points, weights, [0.0, 0.0], 0.025) == pytest.approx(2 / 8)


def test_best_mass_within_finds_the_heaviest_cluster_not_the_mean():
    rng = np.random.default_rng(0)
    # two clusters along a body, 10 cm apart: 40 % at x = 0, 60 % at x = 0.1
    a = rng.normal([0.0, 0.0], 0.003, size=(40, 2))
    b = rng.normal([0.1, 0.0], 0.003, size=(60, 2))
    points = np.vstack([a, b])
    weights = np.ones(100)
    mass, centre = best_mass_within(points, weights, 0.03)
    assert mass == pytest.approx(0.6)
    assert abs(centre[0] - 0.1) < 0.02
    # the weighted mean lies between the clusters, where no disc of 3 cm holds anything
    assert mass_within(points, weights, weights @ points / 100, 0.03) == 0.0
    # an extra centre is tried too: a disc can only gain
    more, _ = best_mass_within(points, weights, 0.05, extra=[0.04, 0.0])
    assert more >= best_mass_within(points, weights, 0.05)[0]


def test_read_belief_measures_along_the_object_axis():
    # particles spread along a body turned 90 degrees: along its axis is world y
    points = np.column_stack([np.zeros(5), np.linspace(-0.04, 0.04, 5), np.zeros(5)])
    read = read_belief(points, np.ones(5), np.array([0.0, 0.04]), np.array([0.0, 0.0, np.pi / 2]),
                       0.03)
    assert read["along_std_m"] == pytest.approx(np.sqrt(np.mean(points[:, 1] ** 2)), abs=1e-4)
    assert read["std_m"] == read["along_std_m"]
    assert read["p_here"] == pytest.approx(2 / 5)  # y = 0.02 and 0.04 (0.01 is not a particle)
    assert read["p_best"] == pytest.approx(3 / 5)
    assert read["hand_to_truth_m"] == pytest.approx(0.04)


def _row(condition, seed, grasped, p_here=None, p_best=None, committed=True, last=None):
    read = {"p_here": p_here, "p_best": p_best, "t": 8.0, "h": 1.0, "along_std_m": 0.02}
    return {"object": "drill", "condition": condition, "seed": seed, "grasped": grasped,
            "failure": None if grasped else "held_elsewhere",
            "n_commits": (2 if last else 1) if committed else 0, "committed": committed,
            "first": read if committed else None,
            "last": (read | (last or {})) if committed else None}


def test_summary_sets_the_forecast_beside_the_count():
    rows = [_row("lmds", 0, True, 0.9, 0.95, last={"p_here": 1.0, "p_best": 1.0}),
            _row("lmds", 1, False, 0.5, 0.6), _row("lmds", 2, False, 0.4, 0.7),
            _row("lmds", 3, False, committed=False), _row("emds", 0, True, 1.0, 1.0)]
    lmds = summarise(rows)["drill"]["lmds"]
    assert (lmds["n"], lmds["grasped"], lmds["failed"]) == (4, 1, 3)
    assert lmds["failed_committed"] == 2 and lmds["never_committed"] == 1
    assert lmds["more_than_one_commit"] == 1
    first, last = lmds["first"], lmds["last"]
    assert first["forecast_failures_here"] == pytest.approx(0.1 + 0.5 + 0.6)
    assert first["forecast_failures_best"] == pytest.approx(0.05 + 0.4 + 0.3)
    assert first["p_best_of_failures"] == [0.6, 0.7]
    # seed 0 let go and closed again where its belief was sure
    assert last["forecast_failures_best"] == pytest.approx(0.4 + 0.3)
    assert summarise(rows)["drill"]["emds"]["first"]["forecast_failures_best"] == 0.0


def test_check_against_names_the_trials_whose_outcome_differs(tmp_path):
    csv = tmp_path / "trials.csv"
    csv.write_text("object,condition,seed,grasped\n"
                   "drill,lmds,0,True\ndrill,lmds,1,True\n")
    rows = [_row("lmds", 0, True, 1, 1), _row("lmds", 1, False, 0.5, 0.5),
            _row("lmds", 2, True, 1, 1)]
    out = check_against(rows, csv)
    assert out["n_compared"] == 3
    assert out["outcomes_differ"] == [["drill", "lmds", 1, "grasped"],
                                      ["drill", "lmds", 2, "not in the CSV"]]


@pytest.mark.parametrize("argv, words", [
    (["drill", "--seeds", "0:5"], "takes no --seeds"),
    (["commit", "--seeds", "5:5"], "FIRST must be less than STOP"),
    (["commit", "--seeds", "a:b"], "expected FIRST:STOP"),
    (["learning_draws", "--seeds=-5:3"], "seeds are non-negative integers"),
    (["learning_draws", "--seeds", "nan:3"], "expected FIRST:STOP"),
    (["learning_draws", "--check-csv", "x.csv"], "takes no --check-csv"),
])
def test_bench_cli_refuses_a_range_it_cannot_use_before_running_anything(argv, words, capsys):
    with pytest.raises(SystemExit) as err:
        bench_main(argv)
    assert err.value.code == 2
    assert words in capsys.readouterr().err


@pytest.mark.parametrize("content, words", [
    (None, "cannot be read as a CSV"),
    (b"object,condition,seed\ndrill,lmds,0\n", "no column grasped"),
    (b"object,condition,seed,grasped\ndrill,lmds,0,maybe\n", "line 2: grasped='maybe'"),
    (b"object,condition,seed,grasped\ndrill,lmds,x1,True\n", "line 2: seed='x1'"),
    (b"\xff\xfe\x00\x01garbage\x00", "cannot be read as a CSV"),
])
def test_a_bad_check_csv_is_one_line_and_exit_2_before_any_trial(tmp_path, capsys, monkeypatch,
                                                                  content, words):
    import emds_lab.bench.commit as commit

    path = tmp_path / "trials.csv"
    if content is not None:
        path.write_bytes(content)
    monkeypatch.setattr(commit, "_trial", lambda job: pytest.fail("a trial ran"))
    with pytest.raises(SystemExit) as err:
        bench_main(["commit", "--seeds", "0:1", "--check-csv", str(path)])
    assert err.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert words in lines[-1] and "Traceback" not in "\n".join(lines)


def test_ctrl_c_in_a_benchmark_is_one_line_and_exit_130(monkeypatch, capsys):
    import emds_lab.bench.commit as commit

    def interrupted(**kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(commit, "run", interrupted)
    assert bench_main(["commit", "--quick"]) == 130
    captured = capsys.readouterr()
    assert captured.err.strip() == "emds-lab-bench: interrupted; no figures written"
    assert captured.out == ""
