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
    module.write_text("def f():\n    from benchmarks.store import Layout\n    import algorithms.voila\n")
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
    graph["benchmarks.suites"] = graph["benchmarks.suites"] | {"benchmarks.figures"}  # figures imports suites
    with pytest.raises(graphlib.CycleError):
        tuple(graphlib.TopologicalSorter(graph).static_order())


ANALYSIS = ("benchmarks.metrics", "benchmarks.differences", "benchmarks.claims", "benchmarks.tables",
            "benchmarks.figures", "benchmarks.behaviour")
"""Pure post-processing: frames and figures from a results folder."""
RUNNER = ("benchmarks.run", "benchmarks.lifecycle", "benchmarks.cells", "benchmarks.executors",
          "benchmarks.budget")
"""What trains and commits cells."""


def test_analysis_never_imports_the_runner():
    graph = module_graph()
    assert set(ANALYSIS) <= set(graph)
    offenders = [f"{m} imports {t}" for m in ANALYSIS for t in sorted(graph[m]) if t in RUNNER]
    assert not offenders, "\n".join(offenders)
