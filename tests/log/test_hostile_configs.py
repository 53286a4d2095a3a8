"""emds-lab-replay on logs whose config was crafted by someone else.

Each crafted log is a real fig1a log with its config record replaced. Whatever the
config holds, replay must: exit 2 with one clear line (no traceback), run nothing the
project did not register (a sentinel file must not appear), write nothing outside the
folder named with --plot, and finish in seconds.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from emds_lab.cli.replay import main

from .hostile import read_all, rewrite

SECONDS = 20  # generous bound on any one replay of a hostile file


@pytest.fixture(scope="module")
def base_yaml(fig1a_run) -> str:
    return read_all(fig1a_run / "run.mcap")[0]["config"]["yaml"]


def _od_block(text: str) -> str:
    return text[text.index("od:\n"):text.index("modulation:\n")]


def _payloads(base: str, sentinel: Path) -> dict[str, str]:
    """Crafted configs; every one would create ``sentinel`` if its code ran."""
    touch = f"{{_target_: os.makedirs, name: {sentinel}}}"
    od = _od_block(base)
    return {
        "decode_whole_node": base.replace(od, f"od: \"${{oc.decode:'{touch}'}}\"\n"),
        "decode_in_list": base.replace("  - 1.2\n  - 0.4",
                                       f"  - \"${{oc.decode:'[{touch}]'}}\"\n  - 0.4"),
        "decode_in_value": base.replace("  A: 10.0", f"  A: \"${{oc.decode:'{touch}'}}\""),
        "create": base.replace(od, f"od: \"${{oc.create:'{touch}'}}\"\n"),
        "env": base.replace("name: fig1a", "name: ${oc.env:HOME}"),
        "custom_resolver": base.replace("name: fig1a", "name: ${emds_evil:x}"),
        "target_in_list": base.replace("  - 1.2\n  - 0.4", f"  - {touch}\n  - 0.4"),
        "target_by_interpolation": base.replace(
            "_target_: emds_lab.tasks.components.linear_od", "_target_: ${evil}")
        + f"evil: os.makedirs\nname: {sentinel}\n",
        "node_by_interpolation": base.replace(od, "od: ${evil}\n") + f"evil: {touch}\n",
        "escaped_interpolation": base.replace("name: fig1a", "name: \\${oc.env:HOME}"),
        "target_in_string": base.replace("name: fig1a", f"name: '{touch}'"),
    }


CASES = list(_payloads("od:\nmodulation:\n", Path("x")))


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("mode", ["--check", "--plot"])
def test_crafted_config_runs_nothing(case, mode, fig1a_run, base_yaml, tmp_path, capsys):
    sentinel = tmp_path / "SENTINEL"
    log = rewrite(fig1a_run / "run.mcap", tmp_path / f"{case}.mcap",
                  _payloads(base_yaml, sentinel)[case])
    out = tmp_path / "out"
    args = [str(log), mode] + ([str(out)] if mode == "--plot" else [])
    start = time.monotonic()
    code = main(args)
    err = capsys.readouterr().err
    assert time.monotonic() - start < SECONDS
    assert not sentinel.exists(), f"{case}: the log's code ran"
    assert code == 2, f"{case}: exit {code}, stderr {err[-500:]}"
    assert err.startswith("emds-lab-replay: error:") and err.count("\n") == 1, err
    assert not out.exists() or not any(out.iterdir())


def _over_the_limits(base: str) -> dict[str, tuple[str, str]]:
    """Crafted configs over a bound or with a bad pairing; and the key the error names."""
    log_block = base[base.index("log:\n"):base.index("sweep:\n")]
    signal_block = base[base.index("signal:\n"):base.index("hs_model:\n")]
    return {
        "duration": (base.replace("  duration: 4.0", "  duration: 1000000000.0"),
                     "task.duration"),
        "time_step": (base.replace("  dt: 0.005", "  dt: 1.0e-09"), "plant.dt"),
        "memory": (base.replace("  duration: 4.0", "  duration: 3600.0")
                   .replace("  dt: 0.005", "  dt: 0.001"), "plant.dt"),
        "magnitude": (base.replace("  A: 10.0", "  A: 1.0e+308"), "od.A"),
        "position": (base.replace("  - 1.2\n  - 0.4", "  - 1.0e+308\n  - 1.0e+308"),
                     "task.x0[0]"),
        "unknown_top_level_key": (base + "sed: 1\n", "sed"),
        "deleted_log": (base.replace(log_block, ""), "log"),
        "component_without_target": (base.replace(
            "  _target_: emds_lab.tasks.components.linear_od\n", ""), "od"),
        "contact_signal_without_a_wrench": (base.replace(
            signal_block, "signal:\n  _target_: emds_lab.signals.contact.ContactTimerSignal\n"),
            "signal"),
    }


@pytest.mark.parametrize("case", list(_over_the_limits(
    "task:\n  duration: 4.0\nlog:\nsignal:\nhs_model:\nsweep:\n")))
@pytest.mark.parametrize("mode", ["--check", "--plot"])
def test_config_over_a_bound_is_refused_in_one_line(case, mode, fig1a_run, base_yaml, tmp_path,
                                                    capsys):
    text, key = _over_the_limits(base_yaml)[case]
    assert text != base_yaml
    log = rewrite(fig1a_run / "run.mcap", tmp_path / f"{case}.mcap", text)
    out = tmp_path / "out"
    start = time.monotonic()
    code = main([str(log), mode] + ([str(out)] if mode == "--plot" else []))
    err = capsys.readouterr().err
    assert time.monotonic() - start < SECONDS
    assert code == 2, f"{case}: exit {code}, stderr {err[-500:]}"
    assert err.startswith(f"emds-lab-replay: error: {key}: expected ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("yaml_text, expected", [
    ("seed: !!python/object/apply:os.makedirs ['{sentinel}']\n", "tag"),
    ("seed: !!python/name:os.system\n", "tag"),
    ("seed: !!binary aGVsbG8=\n", "tag"),
    ("seed: !!set {{a, b}}\n", "tag"),
    ("task: !!python/object/new:pathlib.Path ['{sentinel}']\n", "tag"),
])
def test_yaml_tags_are_refused_without_a_traceback(yaml_text, expected, fig1a_run, base_yaml,
                                                   tmp_path, cli):
    sentinel = tmp_path / "SENTINEL"
    text = yaml_text.format(sentinel=sentinel) + base_yaml.replace("seed: 0\n", "", 1)
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "tag.mcap", text)
    proc = cli("emds_lab.cli.replay", str(log), "--check", timeout=SECONDS * 3)
    assert proc.returncode == 2, proc.stderr[-1000:]
    assert "Traceback" not in proc.stderr and expected in proc.stderr
    assert not sentinel.exists()


def _alias_bomb(levels: int = 9) -> str:
    lines = ["l0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, levels):
        refs = ", ".join([f"*l{i - 1}"] * 9)
        lines.append(f"l{i}: &l{i} [{refs}]")
    return "\n".join(lines) + "\n"


def _interpolation_bomb(levels: int = 24) -> str:
    lines = ["b0: [x, x]"] + [f"b{i}: ['${{b{i - 1}}}', '${{b{i - 1}}}']"
                              for i in range(1, levels)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("kind", ["alias_bomb", "interpolation_bomb", "huge", "deep"])
@pytest.mark.parametrize("mode", ["--check", "--plot"])
def test_metadata_bombs_end_in_seconds_with_exit_2(kind, mode, fig1a_run, base_yaml, tmp_path,
                                                   cli):
    extra = {
        "alias_bomb": _alias_bomb,
        "interpolation_bomb": _interpolation_bomb,
        "huge": lambda: "padding: '" + "x" * (40 * 2**20) + "'\n",
        "deep": lambda: "deep: " + "[" * 20000 + "]" * 20000 + "\n",
    }[kind]()
    log = rewrite(fig1a_run / "run.mcap", tmp_path / f"{kind}.mcap", base_yaml + extra)
    args = [str(log), mode] + ([str(tmp_path / "out")] if mode == "--plot" else [])
    start = time.monotonic()
    proc = cli("emds_lab.cli.replay", *args, timeout=SECONDS * 3)
    assert time.monotonic() - start < SECONDS * 3
    assert proc.returncode == 2, proc.stderr[-1000:]
    assert "Traceback" not in proc.stderr and "error" in proc.stderr


@pytest.mark.parametrize("name", ["{outside}/abs_escape", "../../rel_escape", "..", "a/../../b",
                                  "\x1b[31mred", "/", "~/home_escape"])
def test_a_task_name_that_is_not_a_file_name_is_refused_before_plotting(
        name, fig1a_run, base_yaml, tmp_path, capsys):
    """The log's ``task.name`` names its figures: a path (or a name with control
    characters) is refused by the config check, one line, exit 2, nothing written."""
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    out = tmp_path / "deep" / "er" / "out"
    crafted = base_yaml.replace("name: fig1a", f"name: {json.dumps(name.format(outside=outside))}")
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "names.mcap", crafted)
    before = {p for p in tmp_path.rglob("*")}
    code = main([str(log), "--plot", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "task.name" in err and "not a path" in err and len(err.strip().splitlines()) == 1
    new = {p for p in tmp_path.rglob("*")} - before
    assert not [p for p in new if p.is_file()]
    assert not any(outside.iterdir())


def test_plot_of_a_hidden_name_writes_only_visible_files_inside_the_folder(
        fig1a_run, base_yaml, tmp_path, capsys):
    out = tmp_path / "deep" / "er" / "out"
    crafted = base_yaml.replace("name: fig1a", 'name: ".hidden"')
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "names.mcap", crafted)
    before = {p for p in tmp_path.rglob("*")}
    code = main([str(log), "--plot", str(out)])
    capsys.readouterr()
    assert code == 0
    written = [p for p in {p for p in tmp_path.rglob("*")} - before if p.is_file()]
    assert written, "no figure was drawn"
    for path in written:
        assert path.resolve().is_relative_to(out.resolve()), f"{path} is outside {out}"
    assert not any(p.name.startswith(".") for p in written)


def test_allow_any_target_says_what_it_will_run(fig1a_run, base_yaml, tmp_path, capsys):
    assert "object: null\n" in base_yaml
    crafted = base_yaml.replace("object: null\n", "object:\n  _target_: builtins.dict\n")
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "foreign.mcap", crafted)
    assert main([str(log), "--check"]) == 2
    assert "builtins.dict" in capsys.readouterr().err
    assert main([str(log), "--check", "--allow-any-target"]) == 0
    err = capsys.readouterr().err
    assert "--allow-any-target" in err and "object: builtins.dict" in err


def test_text_from_the_log_is_printed_escaped(tmp_path, capsys):
    from mcap.writer import Writer

    path = tmp_path / "ansi.mcap"
    with path.open("wb") as fh:
        writer = Writer(fh)
        writer.start(profile="", library="hostile-test")
        writer.add_metadata("\x1b]0;pwned\x07", {"k": "v"})
        schema = writer.register_schema("emds_lab.Metrics", "jsonschema", b"{}")
        channel = writer.register_channel("/metrics", "json", schema)
        writer.add_message(channel, log_time=0, publish_time=0,
                           data=json.dumps({"\x1b[2Jkey": "\x1b[31mvalue"}).encode())
        writer.finish()
    assert main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\\x1b[2Jkey" in out and "\\x1b]0;pwned" in out
