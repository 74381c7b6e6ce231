"""The tests follow the packages they test, and no test module imports another.

Every ``test_*.py`` sits in ``tests/<package>/`` for a package of ``tuner/`` (or in
``tests/project/``, the repository as a whole); what tests share lives in
``tests/helpers/`` (and the fixtures in ``tests/conftest.py``), so a test module is never
imported for its helpers. Read from the files' own imports (their AST), as
tests/project/test_layers.py reads tuner's.
"""

from __future__ import annotations

import ast

from tests.helpers import ROOT

TESTS = ROOT / "tests"
PACKAGES = {path.name for path in (ROOT / "tuner").iterdir() if (path / "__init__.py").is_file()}


def _test_modules() -> list:
    return sorted(TESTS.rglob("test_*.py"))


def _imported(path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def test_every_test_file_sits_with_the_package_it_tests():
    folders = {path.parent.relative_to(TESTS).as_posix() for path in _test_modules()}
    assert folders <= PACKAGES | {"project"}, sorted(folders - PACKAGES - {"project"})
    assert not list(TESTS.glob("test_*.py")), "a test file at the top of tests/: move it to its package's folder"
    for folder in {TESTS / name for name in folders} | {TESTS / "helpers"}:
        assert (folder / "__init__.py").is_file(), folder  # tests.<package>.test_x: unique module names


def _test_imports(path) -> list[str]:
    """What ``path`` imports of a test module (``test_*``) or of a helper the way a test
    directory on ``sys.path`` would reach it (``conftest``, ``small_spec``, ...)."""
    loose = {"conftest", "small_spec", "hostile", "headless"}
    return sorted(
        name
        for name in _imported(path)
        if any(part.startswith("test_") for part in name.split(".")) or name.split(".")[0] in loose
    )


def test_no_test_module_imports_another():
    found = {path.relative_to(ROOT).as_posix(): _test_imports(path) for path in _test_modules()}
    assert {name: imports for name, imports in found.items() if imports} == {}


def test_the_check_finds_a_planted_import(tmp_path):
    planted = tmp_path / "test_planted.py"
    planted.write_text(
        "import yaml\nfrom tests.helpers import ROOT\nfrom tests.results.test_export import export\nimport conftest\n",
        encoding="utf-8",
    )
    assert _test_imports(planted) == ["conftest", "tests.results.test_export", "tests.results.test_export.export"]
