"""The start-up benchmark: each case's median wall time and exit code."""

from emds_lab.bench import startup


def test_startup_quick_times_each_case_with_its_exit_code(monkeypatch):
    monkeypatch.setattr(startup, "CASES", {"wrong_type": ["seed=abc"]})
    out = startup.run(quick=True)
    assert out["repeat"] == 3 and out["wrong_type_exit_code"] == 2
    assert set(out) == {"repeat", "checkout", "python_pass_s", "wrong_type_s",
                        "wrong_type_exit_code"}
    # the interpreter alone is part of each case
    assert out["wrong_type_s"] > out["python_pass_s"] > 0
