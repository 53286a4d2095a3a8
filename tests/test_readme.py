"""Every example of the documentation runs: each ```bash, ```yaml and ```python block.

The pages are README.md and the pages of docs/ in the order of docs/index.md's tables of
contents (:data:`PAGES`); their blocks are found by parsing them, so a block added later is
tested too, and a page with blocks that no table of contents lists fails
(:func:`test_every_page_with_examples_is_tested`). The blocks run in that order in one
scratch directory (``runs/`` is written there, as for a user), the CLIs as the console
scripts of pyproject.toml; a command shown on several pages runs once. A ```yaml block whose
header names a path (``# my_configs/task/x.yaml``) is written to that path, verbatim, for the
commands after it. Blocks that only show output are ```text or ```console and do not run.

Most commands run exactly as written. The few that cannot are listed in :data:`SPECIAL`
with what runs instead and why; the mapping is asserted, not assumed:

- ``Reduced``: a study (hundreds of trials) runs as the same command plus overrides that
  keep a few trials; the full command's trial count is computed from the composed config
  (Hydra's basic sweeper splitting its ``hydra.sweeper.params`` and overrides) and must be
  the number the page states.
- ``Smaller``: run with arguments appended that make it smaller (``emds-lab-bench``: the
  smallest benchmark, ``--quick``; tests/bench runs each benchmark ``--quick``);
  ``Benchmarks``: a command naming some benchmarks is checked to name ``emds-lab-bench``'s.
- ``Substitute``: placeholders (``runs/<date>/<time>_fig1a``) become the outputs of the
  commands before, ``...`` a small sweep.
- ``ComposeOnly``: needs what a test machine lacks (a SLURM cluster, a Ray cluster); the
  command's config is composed with Hydra's API and the launcher checked.
- ``SetUp``: ``pip install`` lines are run by CI itself (``.ci/run``): the line must be the
  one in ``.ci/run``; what follows ``&&`` runs unless it is ``pytest`` (this suite).
- ``Venv``: creating and activating a virtual environment, which ``.ci/run`` does the same
  way; the environment is created in the scratch directory (without pip) and its activation
  script must exist (activating it would not outlast the command).
- ``Watched``: a live run that waits for Foxglove (``log.live_wait_s``) runs as written
  while a loopback Foxglove WebSocket client (``tests/log/test_live.py``) connects to the
  port the run logs, subscribes, and must receive the run's messages.

A block holding a command listed in :data:`SLOW` is marked ``slow`` (``pytest --all`` runs
it): another test of the fast tier runs the same code.

A command not in the table must run as written within :data:`DEFAULT_TIMEOUT` seconds and
must not contain a placeholder; a longer new example fails with a message saying to add it
to the table. A table entry that no longer matches a command of the pages fails too.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from emds_lab.cli.bench import BENCHMARKS
from emds_lab.paths import CONF_DIR
from emds_lab.sweep.progress import count_trials

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOCS = REPO / "docs"
DEFAULT_TIMEOUT = 180.0  # s, for a command not in SPECIAL
# s, for the studies and benchmarks run smaller: a hang guard, not a speed test (`emds-lab-bench
# --quick` took 305 s alone, 380 s beside the other pytest-xdist worker and over 600 s on a
# machine loaded 3.5 times over)
LONG_TIMEOUT = 1800.0
PLACEHOLDER = re.compile(r"<[^>]*>|\.\.\.|\bSWEEP_[A-Z]\b|\bpartition=P\b")

def console_scripts() -> dict[str, str]:
    """``[project.scripts]`` of pyproject.toml: name -> "module:function" (no tomllib on 3.10)."""
    text = (REPO / "pyproject.toml").read_text()
    section = re.search(r"^\[project\.scripts\]\n(.*?)(?=^\[)", text, re.S | re.M).group(1)
    return dict(re.findall(r'^([\w-]+)\s*=\s*"([\w.]+:\w+)"', section, re.M))


SCRIPTS = console_scripts()


# --- the special treatments ------------------------------------------------------------
@dataclass
class Reduced:
    """Run with ``extra`` overrides appended; the full sweep has ``full_trials`` trials."""

    extra: list[str]
    full_trials: int
    trials: int
    why: str


@dataclass
class Smaller:
    """Run with ``extra`` arguments appended (not a sweep)."""

    extra: list[str]
    why: str


@dataclass
class Benchmarks:
    """The named benchmarks are ``emds-lab-bench``'s."""


@dataclass
class Substitute:
    """Replace placeholders: ``{placeholder: rule}``; a rule names a produced output."""

    rules: dict[str, str]
    timeout: float = DEFAULT_TIMEOUT


@dataclass
class ComposeOnly:
    """Compose the command's config and check ``hydra.launcher._target_`` ends with it."""

    launcher: str
    why: str
    rules: dict[str, str] = field(default_factory=dict)


@dataclass
class SetUp:
    """``pip install ... && then``: the install is .ci/run's; ``then`` runs (not pytest)."""


@dataclass
class Venv:
    """``python3 -m venv DIR && source DIR/bin/activate``: as .ci/run makes its environment."""


@dataclass
class Watched:
    """A live run waiting for Foxglove: a loopback client connects to the logged port."""


SMALL_SWEEP = "task=fig1a task.plot=false seed=0,1"
SPECIAL: dict[str, object] = {
    "python3 -m venv .venv && source .venv/bin/activate": Venv(),
    "pip install -e '.[test]' && emds-lab": SetUp(),
    "pip install -e '.[test,ray]' && pytest": SetUp(),
    "emds-lab -m experiment=exp1": Reduced(
        ["object=cylinder", "seed=0"], full_trials=300, trials=2,
        why="300 trials of 30 s; the same study with one object and one seed"),
    "emds-lab -m experiment=exp2a": Reduced(
        ["seed=0"], full_trials=150, trials=3, why="150 trials; the 3 conditions, one layout"),
    "emds-lab-report runs/multirun/<date>/<time> --preset exp1_paper": Substitute(
        {"runs/multirun/<date>/<time>": "sweep:experiment=exp1"}),
    "emds-lab-report runs/multirun/<date>/<time>": Substitute(
        {"runs/multirun/<date>/<time>": "sweep:latest"}),
    "emds-lab-report SWEEP_A --compare SWEEP_B": Substitute(
        {"SWEEP_A": "sweep:task=fig1a od.A=5,10", "SWEEP_B": "sweep:hydra.launcher.n_jobs=4"}),
    "emds-lab -m hydra.launcher.n_jobs=4 ...": Substitute({"...": SMALL_SWEEP}),
    "emds-lab -m hydra/launcher=slurm_local ...": Substitute({"...": SMALL_SWEEP}, 300),
    "emds-lab -m hydra/launcher=slurm hydra.launcher.partition=P experiment=exp1": ComposeOnly(
        "SlurmLauncher", why="needs a SLURM cluster (slurm_local runs the same code path)"),
    "emds-lab -m hydra/launcher=ray_cluster ...": ComposeOnly(
        "RayLauncher", why="starts a Ray cluster on 2 shared cores", rules={"...": "task=fig1a"}),
    "emds-lab -m hydra/launcher=ray_cluster hydra.launcher.ray.init.address=auto ...": ComposeOnly(
        "RayLauncher", why="starts a Ray cluster on 2 shared cores", rules={"...": "task=fig1a"}),
    "emds-lab task=learn_gpmds task.learn.od_artifact=runs/<...>_learn_od/od.json": Substitute(
        {"runs/<...>_learn_od/od.json": "file:*_learn_od/od.json"}),
    "emds-lab task=rollout od=learned od.path=<od.json> modulation=gp_mds "
    "modulation.path=<gp_mds.json> hs_model=learned hs_model.path=<hs.json> signal=ramp":
        Substitute({"<od.json>": "file:*_learn_od/od.json",
                    "<gp_mds.json>": "file:*_learn_gpmds/gp_mds.json",
                    "<hs.json>": "file:*_learn_hs/hs.json"}),
    "emds-lab-replay runs/<date>/<time>_fig1a": Substitute(
        {"runs/<date>/<time>_fig1a": "run:fig1a"}),
    "emds-lab-replay runs/<date>/<time>_fig1a --json": Substitute(
        {"runs/<date>/<time>_fig1a": "run:fig1a"}),
    "emds-lab-replay runs/<date>/<time>_fig1a --plot out/": Substitute(
        {"runs/<date>/<time>_fig1a": "run:fig1a"}),
    "emds-lab-replay runs/<date>/<time>_fig1a --animate fig1a.gif": Substitute(
        {"runs/<date>/<time>_fig1a": "run:fig1a"}),
    "emds-lab-replay runs/<date>/<time>_fig1a/run.mcap --check": Substitute(
        {"runs/<date>/<time>_fig1a": "run:fig1a"}),
    "emds-lab log.live=true log.live_port=0 log.live_wait_s=30": Watched(),
    "emds-lab-bench": Smaller(["ds", "--quick"], why="every benchmark takes minutes; the CLI "
                              "with the smallest (tests/bench runs each one --quick)"),
    "emds-lab-bench ds log pf trial": Benchmarks(),
    "emds-lab-results exp1 --seeds 6000:6050": Smaller(
        ["--seeds", "1000:1001"],
        why="300 trials per attractor; the same study, one seed per object and condition "
            "(the range the other studies use, so that `all --no-run` finds its sweeps)"),
    "emds-lab-results exp2a --seeds 6000:6050": Smaller(
        ["--seeds", "1000:1001"], why="150 trials; one layout"),
    "emds-lab-results exp2b --seeds 6000:6050": Smaller(
        ["--seeds", "1000:1001"], why="100 trials; one layout"),
    "emds-lab-results eq6 --seeds 0:8": Smaller(["--seeds", "0:1"], why="one demonstration"),
    "emds-lab-results all --seeds 6000:6050": Smaller(
        ["--seeds", "1000:1001", "--no-run"],
        why="all the studies: the page rewritten from the one-seed sweeps just run"),
    "python -m emds_lab.experiments.teachers all --check": Smaller(
        ["--first", "1"], why="22 teaching runs; the first run of each file, compared with "
                              "the head of the shipped file byte for byte"),
}

#: Commands whose blocks are in the slow tier, and the fast test that runs the same code
SLOW: dict[str, str] = {
    "emds-lab task=learn_od": "tests/tasks/test_learn_tasks.py (the same chain, and replay)"
                              " and tests/learning/test_entry.py (the fits from configs)",
    "emds-lab -m experiment=exp1": "tests/sweep (small sweeps and their reports)",
    "python -m emds_lab.experiments.teachers all --check":
        "tests/exp1/test_teachers_reproducible.py (the first exp1 teaching run)",
    "emds-lab-results exp1 --seeds 6000:6050": "tests/sweep/test_results_page.py",
    "emds-lab log.live=true log.live_port=0 log.live_wait_s=30": "tests/log/test_live.py",
}


# --- parsing the pages -------------------------------------------------------------------
LANGS = ("bash", "yaml", "python")
FENCE = re.compile(r"^```(bash|yaml|python)\n(.*?)^```", re.S | re.M)


def toctree_pages() -> list[Path]:
    """The pages of docs/index.md's tables of contents, in order (generated ones left out:
    a page listed that is not a file in docs/ is made by the documentation build)."""
    index = (DOCS / "index.md").read_text()
    pages = []
    for body in re.findall(r"^```\{toctree\}\n(.*?)^```", index, re.S | re.M):
        for entry in body.splitlines():
            entry = entry.strip()
            if entry and not entry.startswith(":") and (DOCS / f"{entry}.md").is_file():
                pages.append(DOCS / f"{entry}.md")
    return pages


#: The pages whose blocks run, in this order: README.md, then the documentation's
PAGES: list[Path] = [README, *toctree_pages()]


@dataclass
class Block:
    page: str  # the page's path in the repository
    lang: str
    line: int
    text: str

    @property
    def id(self) -> str:
        return f"{self.page}:L{self.line}-{self.lang}"


def page_blocks(page: Path) -> list[Block]:
    text = page.read_text()
    name = page.relative_to(REPO).as_posix()
    return [Block(name, m.group(1), text.count("\n", 0, m.start()) + 1, m.group(2))
            for m in FENCE.finditer(text)]


def documented_blocks() -> list[Block]:
    """The blocks of every page of :data:`PAGES`, page by page, each in its page's order."""
    return [block for page in PAGES for block in page_blocks(page)]


def commands(block_text: str) -> list[str]:
    """The commands of a bash block: continuations joined, comments dropped, the user's
    quoting kept, runs of spaces made one."""
    out = []
    for line in re.sub(r"\\\n\s*", " ", block_text).splitlines():
        raw, quote = "", None
        for ch in line:
            if quote is None and ch == "#" and (not raw or raw[-1].isspace()):
                break  # a comment
            if ch in "'\"" and quote in (None, ch):
                quote = None if quote == ch else ch
            raw += ch
        if raw.strip():
            out.append(" ".join(raw.split()))
    return out


# --- running -------------------------------------------------------------------------------
class Workspace:
    """The user's directory: runs/ and the outputs of every command so far, in order."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.sweeps: list[tuple[str, Path]] = []  # (command, sweep dir) in creation order
        self.done: set[str] = set()  # commands run so far
        self.env = {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0", "CI": "true",
                    "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}

    def _multirun_dirs(self) -> set[Path]:
        return {p for p in (self.root / "runs" / "multirun").glob("*/*") if p.is_dir()}

    def resolve(self, rule: str) -> str:
        kind, _, what = rule.partition(":")
        if kind == "sweep":
            if what == "latest":
                assert self.sweeps, "no sweep ran before this command"
                return str(self.sweeps[-1][1])
            made = [d for cmd, d in self.sweeps if what in cmd]
            assert made, f"no sweep by a command containing {what!r} ran before"
            return str(made[-1])
        pattern = f"runs/*/*_{what}" if kind == "run" else f"runs/*/{what}"
        found = sorted(self.root.glob(pattern), key=lambda p: p.stat().st_mtime)
        assert found, f"{pattern} not found: run the whole module tests/test_readme.py, in order"
        return str(found[-1].relative_to(self.root))

    def argv(self, command: str) -> list[str]:
        words = shlex.split(command)
        if words[0] in SCRIPTS:
            module, func = SCRIPTS[words[0]].split(":")
            call = f"import sys; from {module} import {func}; sys.argv[0] = {words[0]!r}; " \
                   f"sys.exit({func}())"
            return [sys.executable, "-c", call, *words[1:]]
        if words[0] == "python":
            return [sys.executable, *words[1:]]
        raise AssertionError(f"documented command {command!r}: unknown program {words[0]!r}")

    def run(self, command: str, timeout: float) -> subprocess.CompletedProcess:
        before = self._multirun_dirs()
        try:
            proc = subprocess.run(self.argv(command), cwd=self.root, env=self.env, text=True,
                                  capture_output=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"documented command {command!r} took over {timeout:.0f} s: run it in a "
                        f"reduced form and list it in tests/test_readme.py SPECIAL")
        assert proc.returncode == 0, f"{command!r} exit {proc.returncode}:\n{proc.stderr[-3000:]}"
        for d in sorted(self._multirun_dirs() - before):
            self.sweeps.append((command, d))
        return proc


def watch_live_run(command: str, ws: Workspace) -> None:
    """Run ``command`` while a Foxglove WebSocket client connects to the port it logs (``log
    .live_port=0``: any free port) and subscribes, which ends ``log.live_wait_s``'s wait."""
    import asyncio
    import threading
    import time

    from .log.test_live import EXPECTED, _watch

    proc = subprocess.Popen(ws.argv(command), cwd=ws.root, env=ws.env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    printed: list[str] = []
    port: list[int] = []
    logged = threading.Event()

    def read(stream) -> None:  # both pipes drained, so the run never blocks on one
        for line in stream:
            printed.append(line)
            found = re.search(r"connect to ws://[\d.]+:(\d+)", line)
            if found and not port:
                port.append(int(found.group(1)))
                logged.set()

    readers = [threading.Thread(target=read, args=(s,), daemon=True)
               for s in (proc.stdout, proc.stderr)]
    for reader in readers:
        reader.start()
    try:
        deadline = time.monotonic() + DEFAULT_TIMEOUT
        while not logged.wait(0.2) and proc.poll() is None and time.monotonic() < deadline:
            pass  # until the URL is logged, the run ends or the time is up
        assert logged.wait(5), f"{command!r} logged no live URL:\n{''.join(printed)}"
        seen = asyncio.run(_watch(port[0], proc, time.monotonic() + DEFAULT_TIMEOUT))
        proc.wait(timeout=DEFAULT_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    for reader in readers:
        reader.join(timeout=10)
    assert proc.returncode == 0, f"{command!r} exit {proc.returncode}:\n{''.join(printed)[-3000:]}"
    missing = [topic for topic in EXPECTED if not seen["messages"].get(topic)]
    assert not missing, f"the live client got no message on {missing}: {seen['ops']}"


def substitute(command: str, rules: dict[str, str], ws: Workspace, run: bool = True) -> str:
    """The command with its placeholders replaced (none may be left if it is to ``run``)."""
    for placeholder, rule in rules.items():
        assert placeholder in command, f"{placeholder!r} not in {command!r}"
        value = rule if not re.match(r"^(sweep|run|file):", rule) else ws.resolve(rule)
        command = command.replace(placeholder, value)
    assert not (run and PLACEHOLDER.search(command)), f"placeholder left in {command!r}"
    return command


def hydra_overrides(command: str) -> list[str]:
    return [w for w in shlex.split(command)[1:] if w not in ("-m", "--multirun")]


def composed_trials(overrides: list[str]) -> int:
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    params = OmegaConf.to_container(cfg.hydra.sweeper.params or {}, resolve=False)
    task_overrides = [o for o in overrides if not o.startswith("hydra")]
    total = count_trials(task_overrides, params)
    assert total is not None
    return total


def _installs_at_least(ci_line: str, install: str) -> bool:
    """``pip install -e '.[a,b]'`` in .ci/run covers the README's ``pip install -e '.[a]'``."""
    pattern = re.compile(r"^pip install -e '\.\[([a-z0-9_,]*)\]'")
    ci, readme = pattern.match(ci_line), pattern.match(install)
    if not (ci and readme):
        return ci_line.startswith(install)
    return set(readme.group(1).split(",")) <= set(ci.group(1).split(","))


def run_command(command: str, ws: Workspace) -> None:
    if command in ws.done:  # the same example twice in the pages: it ran already
        return
    ws.done.add(command)
    special = SPECIAL.get(command)
    if special is None:
        assert not PLACEHOLDER.search(command), (
            f"documented command {command!r} has a placeholder: list it in SPECIAL")
        ws.run(command, DEFAULT_TIMEOUT)
    elif isinstance(special, Venv):
        create, _, activate = command.partition(" && ")
        ci = (REPO / ".ci" / "run").read_text()
        assert re.search(r"^python3 -m venv ", ci, re.M), ".ci/run makes no venv this way"
        assert re.search(r"^source \S+/bin/activate", ci, re.M), ".ci/run activates no venv"
        words = shlex.split(create)
        assert words[:3] == ["python3", "-m", "venv"] and len(words) == 4, create
        proc = subprocess.run([sys.executable, "-m", "venv", "--without-pip", words[3]],
                              cwd=ws.root, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        script = shlex.split(activate)
        assert script[0] == "source" and (ws.root / script[1]).is_file(), activate
    elif isinstance(special, SetUp):
        install, _, then = command.partition(" && ")
        ci = (REPO / ".ci" / "run").read_text()
        # .ci/run installs what the README's install installs (the same extras or more)
        assert any(_installs_at_least(line.strip(), install) for line in ci.splitlines()), (
            f"README's {install!r} installs something .ci/run does not")
        if then.strip() != "pytest":
            ws.run(then, DEFAULT_TIMEOUT)
        else:
            assert command in ci, "README's test command differs from .ci/run's"
    elif isinstance(special, Reduced):  # the full sweep has the README's number of trials
        assert composed_trials(hydra_overrides(command)) == special.full_trials
        assert composed_trials(hydra_overrides(command) + special.extra) == special.trials
        n_before = len(ws.sweeps)
        ws.run(f"{command} {' '.join(special.extra)}", LONG_TIMEOUT)
        sweep = ws.sweeps[n_before][1]
        assert len(list(sweep.glob("*/metrics.json"))) == special.trials, sweep
        ws.sweeps[n_before] = (command, sweep)
    elif isinstance(special, Smaller):
        ws.run(f"{command} {' '.join(special.extra)}", LONG_TIMEOUT)
    elif isinstance(special, Benchmarks):
        names = shlex.split(command)[1:]
        assert names and set(names) <= set(BENCHMARKS), (names, BENCHMARKS)
    elif isinstance(special, Substitute):
        ws.run(substitute(command, special.rules, ws), special.timeout)
    elif isinstance(special, Watched):
        watch_live_run(command, ws)
    elif isinstance(special, ComposeOnly):
        overrides = hydra_overrides(substitute(command, special.rules, ws, run=False))
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose("config", overrides=overrides, return_hydra_config=True)
        assert str(cfg.hydra.launcher._target_).endswith(special.launcher)
    else:
        raise AssertionError(special)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Workspace:
    return Workspace(tmp_path_factory.mktemp("readme"))


BLOCKS = documented_blocks()


def test_the_special_table_matches_the_pages():
    found = {c for b in BLOCKS if b.lang == "bash" for c in commands(b.text)}
    pages = ", ".join(p.relative_to(REPO).as_posix() for p in PAGES)
    stale = sorted(set(SPECIAL) - found)
    assert not stale, f"SPECIAL lists commands that are in none of {pages}: {stale}"
    stale = sorted(set(SLOW) - found)
    assert not stale, f"SLOW lists commands that are in none of {pages}: {stale}"
    readme = [b for b in BLOCKS if b.page == "README.md"]
    assert any(b.lang == "yaml" for b in BLOCKS) and any(b.lang == "bash" for b in readme)


def test_every_page_with_examples_is_tested():
    """A page of docs/ with runnable blocks is in a table of contents, hence in PAGES (a
    template of docs/templates/ is tested as the page it renders to)."""
    untested = sorted(p.relative_to(REPO).as_posix() for p in DOCS.rglob("*.md")
                      if not {"_build", "templates"} & set(p.relative_to(DOCS).parts)
                      and p not in PAGES and FENCE.search(p.read_text()))
    assert not untested, f"pages with runnable blocks that docs/index.md does not list: {untested}"


def _tiered(block: Block):
    slow = block.lang == "bash" and any(c in SLOW for c in commands(block.text))
    return pytest.param(block, id=block.id, marks=[pytest.mark.slow] if slow else [])


@pytest.mark.parametrize("block", [_tiered(b) for b in BLOCKS])
def test_documented_block(block: Block, workspace: Workspace):
    if block.lang == "yaml":
        header = re.search(r"^#\s*(\S+\.yaml)\s*$", block.text, re.M)
        assert header, "a YAML example names the file it is saved as in a header comment"
        path = workspace.root / header.group(1)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(block.text)
        return
    if block.lang == "python":
        proc = subprocess.run([sys.executable, "-c", block.text], cwd=workspace.root,
                              env=workspace.env, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        return
    for command in commands(block.text):
        run_command(command, workspace)
