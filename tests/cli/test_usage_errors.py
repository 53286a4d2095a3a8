"""A bad command-line argument is one line on stderr naming it, and exit status 2, for
every command (argparse alone prints the whole usage first)."""

import importlib

import pytest

CASES = [
    ("emds_lab.cli.bench", ["nosuch"], "emds-lab-bench: error: unknown benchmark(s) ['nosuch']"),
    ("emds_lab.cli.bench", ["--against"], "emds-lab-bench: error: argument --against"),
    ("emds_lab.cli.bench", ["ds", "--rounds", "3"], "emds-lab-bench: error: --rounds needs "
                                                    "--against"),
    ("emds_lab.cli.replay", [], "emds-lab-replay: error: the following arguments are required: "
                                "path"),
    ("emds_lab.cli.replay", ["run.mcap", "--tolerance"], "argument --tolerance"),
    ("emds_lab.cli.report", ["sweep", "--nosuch"], "unrecognized arguments: --nosuch"),
    ("emds_lab.cli.results", ["nosuch"], "emds-lab-results: error: argument study: invalid "
                                         "choice: 'nosuch'"),
    ("emds_lab.experiments.teachers", ["all", "--first", "0"], "--first 0: expected >= 1"),
    ("emds_lab.experiments.exp1.teach_hs", ["out.npz"], "the following arguments are required: "
                                                        "run_dirs"),
]


@pytest.mark.parametrize("module, argv, expected", CASES,
                         ids=[f"{m.rsplit('.', 1)[1]}-{' '.join(a)}" for m, a, _ in CASES])
def test_a_bad_argument_is_one_line_and_exit_2(module, argv, expected, capsys):
    main = importlib.import_module(module).main
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert expected in lines[0] and lines[0].endswith("--help)"), lines[0]


def test_help_still_prints_the_usage(capsys):
    from emds_lab.cli.bench import main

    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.startswith("usage: emds-lab-bench")
