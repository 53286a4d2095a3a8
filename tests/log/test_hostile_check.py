"""``emds-lab-replay --check`` is a verdict: exit 0 only when the rerun matches the log (same
rows, every logged field within the stated tolerance, equal metrics); exit 1 naming the
first differing topic, field and time; ``--json`` carries ``ok``."""

from __future__ import annotations

import json

import pytest

from .hostile import rewrite


def _check(cli, log):
    proc = cli("emds_lab.cli.replay", str(log), "--check", "--json", timeout=300)
    assert "Traceback" not in proc.stderr
    return proc, (json.loads(proc.stdout)["check"] if proc.stdout.strip() else None)


def test_an_untouched_log_checks_ok_and_states_its_tolerance(fig1a_run, cli):
    proc, result = _check(cli, fig1a_run)
    assert proc.returncode == 0, proc.stderr
    assert result["ok"] is True and result["first_difference"] is None
    assert result["rows_logged"] == result["rows_rerun"] == 801
    assert result["tolerance"] == 1e-9 and "tol" in result["tolerance_rule"]
    text = cli("emds_lab.cli.replay", str(fig1a_run), "--check", timeout=300)
    assert text.returncode == 0 and "check     ok" in text.stdout and "1e-09" in text.stdout


@pytest.mark.parametrize("field, change", [("x", 0.5), ("xdot", 1e-6), ("h", 1e-3)])
def test_a_tampered_state_field_fails_naming_topic_field_and_time(field, change, fig1a_run,
                                                                  tmp_path, cli):
    def edit(topic, t, message):
        if topic == "/loop/state" and abs(t - 2.0) < 1e-9:
            value = message[field]
            message[field] = ([value[0] + change] + value[1:] if isinstance(value, list)
                              else value + change)
        return message

    log = rewrite(fig1a_run / "run.mcap", tmp_path / "tampered.mcap", edit=edit)
    proc, result = _check(cli, log)
    assert proc.returncode == 1, proc.stderr
    assert result["ok"] is False
    first = result["first_difference"]
    assert (first["topic"], first["field"], first["t"]) == ("/loop/state", field, 2.0)
    text = cli("emds_lab.cli.replay", str(log), "--check", timeout=300)
    assert text.returncode == 1
    assert "FAILED" in text.stdout and f"field {field}" in text.stdout and "t = 2 s" in text.stdout


def test_a_log_with_half_its_rows_fails(fig1a_run, tmp_path, cli):
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "half.mcap",
                  edit=lambda topic, t, m: None if topic == "/loop/state" and t > 2.0 else m)
    proc, result = _check(cli, log)
    assert proc.returncode == 1, proc.stderr
    assert result["ok"] is False and result["rows_logged"] == 401 and result["rows_rerun"] == 801
    assert result["first_difference"]["field"] == "rows"
    assert result["first_difference"]["t"] == pytest.approx(2.005)


def test_tampered_metrics_fail(fig1a_run, tmp_path, cli):
    def edit(topic, t, message):
        if topic == "/metrics":
            message["path_length"] += 1.0
        return message

    log = rewrite(fig1a_run / "run.mcap", tmp_path / "metrics.mcap", edit=edit)
    proc, result = _check(cli, log)
    assert proc.returncode == 1, proc.stderr
    assert result["ok"] is False
    assert result["first_difference"]["topic"] == "/metrics"
    assert result["first_difference"]["field"] == "path_length"


def test_tolerance_is_an_option(fig1a_run, tmp_path, cli):
    def edit(topic, t, message):
        if topic == "/loop/state" and abs(t - 1.0) < 1e-9:
            message["x"][1] += 1e-7
        return message

    log = rewrite(fig1a_run / "run.mcap", tmp_path / "tiny.mcap", edit=edit)
    strict = cli("emds_lab.cli.replay", str(log), "--check", timeout=300)
    loose = cli("emds_lab.cli.replay", str(log), "--check", "--tolerance", "1e-6", timeout=300)
    assert (strict.returncode, loose.returncode) == (1, 0), strict.stderr + loose.stderr
    bad = cli("emds_lab.cli.replay", str(log), "--check", "--tolerance", "-1", timeout=60)
    assert bad.returncode == 2 and "--tolerance" in bad.stderr

