"""The documentation pages rendered from result files equal their rendering, and every range
a page calls held out ran once, on the code it names (``docs/results/registry.json``)."""

import csv
import json
import re
from pathlib import Path

import pytest
import yaml

from emds_lab.cli.results import main
from emds_lab.experiments import pages
from emds_lab.experiments import registry as REG
from emds_lab.experiments import results as R
from emds_lab.experiments.study import Seeds
from emds_lab.sweep.runs import Run

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
RERENDER = "differs from its rendering: run `emds-lab-results pages` and commit the page"


def _metas() -> dict[str, dict]:
    return {name: json.loads((DOCS / "results" / f"{name}.json").read_text())
            for name in R.SECTIONS if (DOCS / "results" / f"{name}.json").is_file()}


def test_every_template_renders_to_its_committed_page():
    rendered = pages.templates(ROOT)
    assert DOCS / "results" / "notes.md" in rendered and DOCS / "findings.md" in rendered
    for page, text in rendered.items():
        assert page.read_text() == text, f"{page.relative_to(ROOT)} {RERENDER}"


def test_a_template_keeps_its_pages_runnable_blocks_as_written():
    """The commands ``tests/test_readme.py`` runs are those of the template: no field in them."""
    block = re.compile(r"^```(?:bash|yaml|python)\n.*?^```$", re.M | re.S)
    blocks = 0
    for tpl in sorted((DOCS / "templates").glob("*.md")):
        text = tpl.read_text()
        page = ROOT / pages.PAGE.match(text).group(1)
        assert block.findall(text) == block.findall(page.read_text()), tpl.name
        blocks += len(block.findall(text))
    assert blocks, "no template holds a runnable block"


def test_the_results_page_is_its_sections_under_an_intro_from_their_json():
    assert (DOCS / "results.md").read_text() == R.page(DOCS), f"docs/results.md {RERENDER}"
    metas = _metas()
    assert {"exp1_mode", "exp1_mean", "exp2a", "exp2b", "eq6", "fig1"} <= set(metas)
    intro = R.intro(DOCS)
    for m in metas.values():
        assert f"| {m['title']} |" in intro and f"`{m['commit']}`" in intro
    for name in ("exp1_mode", "exp1_mean", "exp2a", "exp2b"):  # each header is its JSON
        text = (DOCS / "results" / f"{name}.md").read_text()
        assert text.startswith("\n".join(R.header(metas[name]))), name


def _runs_from_csv(path: Path) -> list[Run]:
    def value(text: str):
        if text == "":
            return None
        if text in ("True", "False"):
            return text == "True"
        try:
            return int(text) if re.fullmatch(r"-?\d+", text) else float(text)
        except ValueError:
            return text

    runs = []
    for row in csv.DictReader(path.open()):
        keys = {k: row[k] for k in ("object", "condition", "seed")}
        runs.append(Run(Path("_".join(keys.values())), keys, "completed",
                        {k: value(row[k]) for k in R.TRIAL_COLUMNS}))
    return runs


@pytest.mark.parametrize("estimate", ["mode", "mean"])
def test_exp1_json_numbers_and_tables_are_those_of_its_trials_csv(estimate):
    meta = _metas()[f"exp1_{estimate}"]
    runs = _runs_from_csv(DOCS / "results" / f"exp1_{estimate}_trials.csv")
    rows, numbers = R.exp1_table(runs)
    assert meta["trials"] == len(runs)
    assert json.loads(json.dumps(numbers, default=float)) == meta["numbers"]
    text = (DOCS / "results" / f"exp1_{estimate}.md").read_text()
    for block in (rows, R.exp1_tests_rows(numbers), R.exp1_restricted_rows(numbers)):
        assert "\n".join(block) in text


#: How a page calls a seed range held out (or fresh); each pattern captures START and END.
HELD_OUT_PHRASES = (
    r"held[- ]out seeds (\d+)[-:](\d+)",
    r"[Ss]eeds (\d+)[-:](\d+) \(held out\)",
    r"\| (\d+)-(\d+) \| held out \|",
    r"fresh draws[^.]*?\(seeds (\d+)-(\d+)",
)


def _held_out_mentions(text: str) -> list[Seeds]:
    out = []
    for pattern in HELD_OUT_PHRASES:
        for m in re.finditer(pattern, text):
            start, end = int(m.group(1)), int(m.group(2))
            out.append(Seeds(start, end if ":" in m.group(0) else end + 1))
    return out


def _registry() -> dict:
    return REG.load(DOCS / REG.REGISTRY)


def test_every_section_called_held_out_ran_once_on_the_code_it_names():
    reg = _registry()
    held = 0
    for name, meta in _metas().items():
        if meta["seeds"] is None:
            continue
        seeds = Seeds.parse(meta["seeds"])
        codes = REG.code_states(reg, name, seeds)
        assert meta["commit"] in codes, f"{name}: the registry lacks {meta['commit']}"
        if meta["role"] == REG.HELD_OUT:
            held += 1
            assert REG.held_out_problem(reg, name, seeds, meta["commit"]) is None
    assert held >= 4


def test_no_page_calls_a_range_held_out_that_ran_on_two_code_states():
    reg = _registry()
    texts = {p: p.read_text() for p in (DOCS / "results.md", DOCS / "findings.md",
                                        *sorted((DOCS / "results").glob("*.md")))}
    texts.update({p: json.loads(p.read_text())["conclusion"]
                  for p in sorted((DOCS / "findings").glob("*.json"))})
    found = 0
    for path, text in texts.items():
        for seeds in _held_out_mentions(text):
            found += 1
            studies = {r["study"] for r in reg["ranges"]
                       if REG.code_states(reg, r["study"], seeds)}
            assert studies, f"{path.name}: held-out {seeds} is not in the registry"
            for study in studies:
                codes = REG.code_states(reg, study, seeds)
                assert len(codes) == 1, (f"{path.name} calls {seeds} held out; {study} ran "
                                         f"on {codes}")
    assert found >= 4


def test_the_registry_tells_a_range_run_twice_from_one_run_once(tmp_path):
    path = tmp_path / "registry.json"
    assert REG.record(path, "exp1_mode", Seeds(1000, 1050), "aaa", ["docs/results.md"])
    assert not REG.record(path, "exp1_mode", Seeds(1000, 1050), "aaa", ["docs/results.md"])
    reg = REG.load(path)
    assert REG.role(reg, "exp1_mode", Seeds(1000, 1050), ["aaa"]) == REG.HELD_OUT
    assert REG.held_out_problem(reg, "exp1_mode", Seeds(1000, 1050), "aaa") is None
    # the range's seeds 1000-1029 run again on other code: no longer held out, for either
    REG.record(path, "exp1_mode", Seeds(1000, 1030), "bbb", ["docs/results.md"])
    reg = REG.load(path)
    assert REG.role(reg, "exp1_mode", Seeds(1000, 1050), ["bbb"]) == REG.DEVELOPMENT
    assert "aaa, bbb" in REG.held_out_problem(reg, "exp1_mode", Seeds(1000, 1050), "aaa")
    # another study, or a range next to it, is not touched; dev seeds are never held out
    assert REG.role(reg, "exp2a", Seeds(1000, 1050), ["bbb"]) == REG.HELD_OUT
    assert REG.role(reg, "exp1_mode", Seeds(1050, 1100), ["bbb"]) == REG.HELD_OUT
    assert REG.role(reg, "exp1_mode", Seeds(0, 50), ["aaa"]) == REG.DEVELOPMENT
    assert REG.held_out_problem(reg, "exp1_mode", Seeds(1000, 1060), "aaa") is not None
    path.write_text('{"ranges": [{"study": "x"}]}')
    with pytest.raises(REG.RegistryError, match="registry.json: not a seed-range registry"):
        REG.load(path)


def _exp2a_sweep(root: Path, commit: str) -> None:
    for k, seed in enumerate(range(1000, 1004)):
        for j, cond in enumerate(("emds", "ignore")):
            d = root / f"{k}_{j}"
            (d / ".hydra").mkdir(parents=True)
            (d / ".hydra" / "overrides.yaml").write_text(
                yaml.safe_dump([f"condition={cond}", f"seed={seed}"]))
            (d / "metrics.json").write_text(json.dumps({"reached": True,
                                                        "time_to_reach": 5.0 + k + j}))
    (root / "COMMIT").write_text(commit + "\n")


def test_the_results_command_prints_held_out_only_for_a_range_run_once(tmp_path):
    runs, docs = tmp_path / "runs", tmp_path / "docs"
    _exp2a_sweep(runs / "exp2a_1000_1004", "aaa")
    args = ["exp2a", "--seeds", "1000:1004", "--no-run", "--runs", str(runs), "--docs",
            str(docs)]
    assert main(args) == 0
    assert "Seeds 1000:1004 (held out)" in (docs / "results.md").read_text()
    meta = json.loads((docs / "results" / "exp2a.json").read_text())
    assert (meta["role"], meta["commit"], meta["trials"]) == ("held out", "aaa", 8)
    assert main(args) == 0  # the same sweep again: still one code state
    assert REG.code_states(REG.load(docs / REG.REGISTRY), "exp2a", Seeds(1000, 1004)) == ["aaa"]
    (runs / "exp2a_1000_1004" / "COMMIT").write_text("bbb\n")  # the range rerun on new code
    assert main(args) == 0
    page = (docs / "results.md").read_text()
    assert "Seeds 1000:1004 (development)" in page and "| 1000-1003 | development |" in page


def test_the_pages_command_rewrites_a_stale_page_and_names_a_bad_field(tmp_path, capsys):
    (tmp_path / "docs" / "templates").mkdir(parents=True)
    (tmp_path / "data.json").write_text('{"a": {"b": 0.1234}}')
    tpl = tmp_path / "docs" / "templates" / "p.md"
    tpl.write_text("<!-- page: docs/p.md -->\nx = {{ data.json#/a/b | *100 .1f }} %\n")
    (tmp_path / "docs" / "p.md").write_text("x = 9.9 %\n")
    assert main(["pages", "--docs", str(tmp_path / "docs")]) == 0
    assert (tmp_path / "docs" / "p.md").read_text() == "x = 12.3 %\n"
    tpl.write_text("<!-- page: docs/p.md -->\n{{ data.json#/a/c }}\n")
    assert main(["pages", "--docs", str(tmp_path / "docs")]) == 2
    assert capsys.readouterr().err.strip().endswith("data.json#/a/c: no key 'c'")


def test_csv_fields_filter_on_empty_and_unequal_cells(tmp_path):
    (tmp_path / "t.csv").write_text("o,t\na,1\na,\nb,3\n")
    assert pages.value(tmp_path, "t.csv", "t=count?o=a&t!=") == 1
    assert pages.value(tmp_path, "t.csv", "t=mean?o!=b") == 1.0
    assert pages.value(tmp_path, "t.csv", "t=count?o!=a") == 1
