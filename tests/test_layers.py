"""The packages import one way only: core <- envs <- algorithms <- benchmarks.

Every import statement of every module is read (``ast``, imports inside functions included), so a
lazy upward import is caught too. A world that imported a learner, or a learner that imported the
harness, would make the lower layer untestable and unusable on its own.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {
    "core": {"envs", "algorithms", "benchmarks"},
    "envs": {"algorithms", "benchmarks"},
    "algorithms": {"benchmarks"},
}


def imported_top_level_packages(path: Path) -> set[str]:
    """Top-level package names that the module at ``path`` imports (absolute imports)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_the_checker_sees_a_lazy_upward_import(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from benchmarks.experiment.store import Layout\n    import algorithms.voila\n")
    assert imported_top_level_packages(module) == {"benchmarks", "algorithms"}


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_module_imports_a_higher_layer(package):
    offenders = []
    for path in sorted((ROOT / package).rglob("*.py")):
        bad = imported_top_level_packages(path) & FORBIDDEN[package]
        if bad:
            offenders.append(f"{path.relative_to(ROOT)} imports {', '.join(sorted(bad))}")
    assert not offenders, "layer violations:\n" + "\n".join(offenders)


MODULE_PACKAGES = ("core", "envs", "algorithms", "benchmarks")


def module_graph() -> dict[str, set[str]]:
    """Module name -> the project modules it imports (every import statement, lazy and TYPE_CHECKING ones
    too; ``from pkg import name`` counts as importing ``pkg.name`` when that is a module, else ``pkg``)."""
    modules = {}
    for package in MODULE_PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path

    def resolve(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
            if isinstance(node, ast.Import):
                targets.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, base] if base else up)
                targets.add(base)
                targets.update(f"{base}.{alias.name}" for alias in node.names)
        graph[name] = {t for t in map(resolve, targets) if t and t != name}
    return graph


def test_the_import_graph_has_no_circle():
    import graphlib

    try:
        tuple(graphlib.TopologicalSorter(module_graph()).static_order())
    except graphlib.CycleError as err:
        pytest.fail(f"import circle: {' -> '.join(err.args[1])}")


def test_the_circle_check_sees_a_lazy_circle(tmp_path, monkeypatch):
    import graphlib

    graph = module_graph()
    graph["benchmarks.experiment.suites"] = graph["benchmarks.experiment.suites"] | {"benchmarks.analysis.figures"}
    with pytest.raises(graphlib.CycleError):
        tuple(graphlib.TopologicalSorter(graph).static_order())


BENCHMARK_LAYERS = ("experiment", "analysis", "diagnostics", "runner", "speed", "run")
"""The harness's folders, lowest first; a module may import its own folder and the ones before it.
experiment: what an experiment is and where it lives (config, suites, store); analysis: what a results
folder found (pure functions of stored results); diagnostics: measurements before RL; runner: what trains
and commits cells; speed: benchmarks of all of it; run: the command line."""


def benchmark_layer(module: str) -> int | None:
    """Index in :data:`BENCHMARK_LAYERS` of a ``benchmarks.<layer>...`` module (None for the package root)."""
    parts = module.split(".")
    if parts[0] != "benchmarks" or len(parts) < 2:
        return None
    return BENCHMARK_LAYERS.index(parts[1])


def test_every_harness_module_is_in_a_layer_folder():
    stray = [m for m in module_graph() if m.startswith("benchmarks.") and m.split(".")[1] not in BENCHMARK_LAYERS]
    assert not stray, f"modules outside {BENCHMARK_LAYERS}: {stray}"


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """``"a imports b"`` for every harness module that imports a module of a later folder."""
    offenders = []
    for module, targets in sorted(graph.items()):
        here = benchmark_layer(module)
        if here is not None:
            offenders += [f"{module} imports {t}" for t in sorted(targets)
                          if (there := benchmark_layer(t)) is not None and there > here]
    return offenders


def test_harness_folders_import_downwards_only():
    graph = module_graph()
    assert {m.split(".")[1] for m in graph if m.startswith("benchmarks.")} == set(BENCHMARK_LAYERS)
    offenders = upward_imports(graph)
    assert not offenders, "upward imports between harness folders:\n" + "\n".join(offenders)


def test_the_folder_check_sees_analysis_importing_the_runner():
    graph = module_graph()
    graph["benchmarks.analysis.tables"] = graph["benchmarks.analysis.tables"] | {"benchmarks.runner.lifecycle"}
    assert upward_imports(graph) == ["benchmarks.analysis.tables imports benchmarks.runner.lifecycle"]


def private_name_uses(path: Path) -> list[str]:
    """``from x import _name`` and ``x._name`` in the module at ``path``, for project modules ``x``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found, modules = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in MODULE_PACKAGES:
            found += [f"from {node.module} import {a.name}" for a in node.names
                      if a.name.startswith("_") and not a.name.startswith("__")]
            modules.update(a.asname or a.name for a in node.names)
        elif isinstance(node, ast.Import):
            modules.update((a.asname or a.name).split(".")[0] for a in node.names
                           if a.name.split(".")[0] in MODULE_PACKAGES)
    found += [f"{node.value.id}.{node.attr}" for node in ast.walk(tree)
              if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in modules
              and node.attr.startswith("_") and not node.attr.startswith("__")]
    return found


def test_the_private_name_check_sees_both_forms(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("from benchmarks.runner import cells\nfrom core.cache import _root\n"
                      "def f():\n    return cells._episodes_frame, _root\n")
    assert private_name_uses(module) == ["from core.cache import _root", "cells._episodes_frame"]


def test_no_module_imports_another_modules_private_name():
    """A private name is one module's own: sharing it means it should be public (or the code moved)."""
    offenders = [f"{path.relative_to(ROOT)}: {use}" for package in MODULE_PACKAGES
                 for path in sorted((ROOT / package).rglob("*.py")) for use in private_name_uses(path)]
    assert not offenders, "private names used across modules:\n" + "\n".join(offenders)
