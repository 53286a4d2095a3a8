"""emds-lab-results: the results page from a study's runs (here, runs written by hand)."""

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


def test_bad_seed_range_is_a_clear_error(capsys):
    assert main(["exp1", "--seeds", "10:5", "--no-run"]) == 2
    assert "--seeds '10:5'" in capsys.readouterr().err
