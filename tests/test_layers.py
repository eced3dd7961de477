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
