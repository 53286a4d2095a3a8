"""No import cycles among the modules of the generic tasks and the paper's experiments, and
the experiments' schemas registered from their own packages (the layers themselves:
tests/test_layers.py)."""

import ast
import subprocess
import sys
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, known: set[str]) -> set[str]:
    """The emds_lab modules ``path`` imports anywhere (module level or inside functions)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)  # `from pkg import module`
    return {m for m in found if m in known and m != name}


def _graph(*packages: str) -> dict[str, set[str]]:
    """module -> the modules of ``packages`` it imports."""
    files = [p for pkg in packages for p in (ROOT / pkg.replace(".", "/")).rglob("*.py")]
    known = {_module_name(p) for p in files}
    return {_module_name(p): _imports(p, known) for p in files}


def _edges(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    return sorted((a, b) for a, deps in graph.items() for b in deps)


def test_no_import_cycles_among_tasks_and_experiments():
    graph = _graph("emds_lab.tasks", "emds_lab.experiments")
    assert len(graph) > 20 and len(_edges(graph)) > 20
    try:
        TopologicalSorter(graph).prepare()
    except CycleError as err:
        raise AssertionError(f"import cycle: {' -> '.join(err.args[1])}") from None


def test_experiment_schemas_register_without_the_generic_schemas_importing_them():
    code = ("import sys, emds_lab.tasks.schemas as s\n"
            "before = any(t.startswith('emds_lab.experiments') for t in s.SCHEMAS)\n"
            "import emds_lab.experiments\n"
            "after = sorted(t for t in s.SCHEMAS if t.startswith('emds_lab.experiments'))\n"
            "print(before, len(after))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120, check=True).stdout
    assert out.split() == ["False", "11"]


def test_replay_sits_above_the_experiments_and_below_the_sweep_and_the_cli():
    """Only the sweep, the benchmarks and the CLIs import emds_lab.replay; it imports none of
    them."""
    graph = _graph("emds_lab")
    replay = {m for m in graph if m.startswith("emds_lab.replay")}
    assert {"emds_lab.replay.check", "emds_lab.replay.rerun"} <= replay
    above = ("emds_lab.replay", "emds_lab.sweep", "emds_lab.bench", "emds_lab.cli")
    wrong = [(a, b) for a, b in _edges(graph) if b in replay and not a.startswith(above)]
    assert wrong == []
    wrong = [(a, b) for a, b in _edges(graph)
             if a in replay and b.startswith(above[1:])]
    assert wrong == []
    assert ("emds_lab.cli.replay", "emds_lab.replay") in _edges(graph)
