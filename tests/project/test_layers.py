"""The package's layering, read from its import graph (docs/method.md, the code).

Every ``import`` and ``from ... import`` in ``tuner/`` counts, wherever it sits: at
the top of a module, inside a function (a lazy import) or under ``if TYPE_CHECKING:``.
Relative imports are resolved against the importing module's package. The graph has
one node per module (a package is its ``__init__``); ``from tuner.a import b`` is an
edge to ``tuner.a.b`` when that is a module, else to ``tuner.a``.

The rules (the stages' order ``spec -> model -> design -> results -> gate | report``
is the data's; ``results/`` holds the results directory's format, so it sits low, as
cvxpy's solution type does, and producer and consumers share it without importing
each other):

- no cycle, lazy or type-only imports included;
- each stage imports only the stages in :data:`ALLOWED`: nothing upward;
- ``gate/`` (the independent check) never reaches ``model/`` or ``design/``, not even through another module.

Each test also runs the checker on a small planted package, so the checker is seen
to catch what it is meant to catch.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# stage -> the stages its modules may import (its own included)
ALLOWED: dict[str, frozenset[str]] = {
    "core": frozenset({"core"}),
    "spec": frozenset({"core", "spec"}),
    "results": frozenset({"core", "spec", "results"}),
    "runtime": frozenset({"core", "spec", "runtime"}),
    "model": frozenset({"core", "spec", "results", "model"}),
    "design": frozenset({"core", "spec", "results", "runtime", "model", "design"}),
    "gate": frozenset({"core", "spec", "results", "runtime", "gate"}),
    "report": frozenset({"core", "spec", "results", "runtime", "model", "report"}),
    "api": frozenset({"core", "spec", "results", "runtime", "model", "design", "gate", "report", "api"}),
    # the command line draws what the API returns: never a stage's internals
    "cli": frozenset({"core", "spec", "results", "runtime", "api", "cli"}),
}
# modules of the top package itself: tuner/__init__.py is the API's face (tuner.tune,
# tuner.gate, ...: re-exported on first use), tuner/__main__.py is the command line
TOP_STAGES = {"": "api", "__main__": "cli"}
# the check's own model must share nothing with the design's
CHECK_NEVER_REACHES = ("model", "design")

# No crossing is left: the independent simulation takes the disturbance beta(t) from
# the check's own track geometry (tuner.gate.track), not the design model's. A crossing
# added here must say why, and the test below fails once it is gone.
KNOWN_VIOLATIONS: frozenset[tuple[str, str]] = frozenset()


def module_names(package_dir: Path) -> dict[str, Path]:
    """Every module under ``package_dir``, by dotted name (a package by its own name)."""
    names = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = path.relative_to(package_dir.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _imported(node: ast.AST, module: str, is_package: bool, modules: set[str]) -> set[str]:
    """The modules of the package that one import statement names."""
    if isinstance(node, ast.Import):
        targets = [alias.name for alias in node.names]
    elif isinstance(node, ast.ImportFrom):
        if node.level:
            base = module.split(".") if is_package else module.split(".")[:-1]
            base = base[: len(base) - (node.level - 1)]
            source = ".".join([*base, node.module] if node.module else base)
        else:
            source = node.module or ""
        targets = [f"{source}.{alias.name}" if f"{source}.{alias.name}" in modules else source for alias in node.names]
    else:
        return set()
    found = set()
    for target in targets:
        # `import tuner.a.b` imports tuner.a.b; a name that is not a module is an attribute
        while target and target not in modules:
            target = target.rpartition(".")[0]
        if target:
            found.add(target)
    return found


def import_graph(package_dir: Path) -> dict[str, set[str]]:
    """Module -> the package's modules it imports, from every import statement in it."""
    paths = module_names(package_dir)
    modules = set(paths)
    graph = {}
    for module, path in paths.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        edges = set()
        for node in ast.walk(tree):
            edges |= _imported(node, module, is_package, modules)
        edges.discard(module)
        graph[module] = edges
    return graph


def stage_of(module: str) -> str:
    """The stage of ``tuner.<stage>.…``; the top package's own modules by :data:`TOP_STAGES`."""
    parts = module.split(".")
    if len(parts) == 1:
        return TOP_STAGES[""]
    if parts[1] in TOP_STAGES:
        return TOP_STAGES[parts[1]]
    return parts[1]


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in sorted(graph.get(node, ())):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(found)


def layer_violations(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """Every edge from a stage to a stage it may not import, as ``(importer, imported)``."""
    crossings = set()
    for module, targets in graph.items():
        allowed = ALLOWED.get(stage_of(module))
        for target in targets:
            if allowed is None or stage_of(target) not in allowed:
                crossings.add((module, target))
    return crossings


def reached(graph: dict[str, set[str]], start: str) -> set[str]:
    """Every module that importing ``start`` can load, through any chain of imports."""
    seen, todo = set(), [start]
    while todo:
        module = todo.pop()
        for target in graph.get(module, ()):
            if target not in seen:
                seen.add(target)
                todo.append(target)
    return seen


def check_reaches(graph: dict[str, set[str]], ignored: frozenset[tuple[str, str]] = frozenset()) -> dict[str, set[str]]:
    """Each module of ``gate/`` -> the ``model/`` and ``design/`` modules it loads."""
    pruned = {module: {t for t in targets if (module, t) not in ignored} for module, targets in graph.items()}
    answer = {}
    for module in graph:
        if stage_of(module) == "gate":
            bad = {target for target in reached(pruned, module) if stage_of(target) in CHECK_NEVER_REACHES}
            if bad:
                answer[module] = bad
    return answer


# -- the package ------------------------------------------------------------------------


def test_every_module_is_in_a_known_stage():
    graph = import_graph(ROOT / "tuner")
    assert {stage_of(module) for module in graph} <= set(ALLOWED)
    assert len(graph) > 40  # the graph read the whole package, not an empty folder


def test_the_package_has_no_import_cycle():
    assert cycles(import_graph(ROOT / "tuner")) == []


def test_no_module_imports_a_stage_it_may_not():
    crossings = layer_violations(import_graph(ROOT / "tuner"))
    assert crossings - KNOWN_VIOLATIONS == set()
    assert crossings >= KNOWN_VIOLATIONS, "a known violation is gone: remove it from KNOWN_VIOLATIONS"


def test_the_check_never_reaches_the_design_model():
    graph = import_graph(ROOT / "tuner")
    assert check_reaches(graph, ignored=KNOWN_VIOLATIONS) == {}


# -- the checker on planted packages ------------------------------------------------------


def _plant(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / "tuner" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root / "tuner"


def test_the_checker_catches_a_planted_cycle_and_upward_imports(tmp_path):
    package = _plant(
        tmp_path,
        {
            "__init__.py": "",
            "core/__init__.py": "",
            "core/errors.py": "def lazy():\n    from tuner.spec import schema\n",  # upward, inside a function
            "spec/__init__.py": "",
            "spec/schema.py": "from ..core import errors\n",  # relative, allowed; closes the cycle
            "results/__init__.py": "",
            "results/gains.py": (
                "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from tuner.design.solve import TuneResult\n"
            ),
            "design/__init__.py": "",
            "design/solve.py": "from tuner.results.gains import *\n",
            "gate/__init__.py": "",
            "gate/gate.py": "from . import simulate\nimport tuner.results.gains\n",
            "gate/simulate.py": "from tuner.core.errors import lazy\n",
            "report/__init__.py": "",
            "report/page.py": "from tuner.model import loop\n",
            "model/__init__.py": "",
            "model/loop.py": "from tuner.design import solve\n",  # upward
        },
    )
    graph = import_graph(package)
    assert graph["tuner.gate.gate"] == {"tuner.gate.simulate", "tuner.results.gains"}
    assert graph["tuner.spec.schema"] == {"tuner.core.errors"}
    assert cycles(graph) == [
        ["tuner.core.errors", "tuner.spec.schema"],
        ["tuner.design.solve", "tuner.results.gains"],
    ]
    assert layer_violations(graph) == {
        ("tuner.core.errors", "tuner.spec.schema"),
        ("tuner.results.gains", "tuner.design.solve"),
        ("tuner.model.loop", "tuner.design.solve"),
    }
    # the check imports nothing forbidden itself, but reaches the design through results
    assert check_reaches(graph) == {
        "tuner.gate.gate": {"tuner.design.solve"},
    }


def test_the_checker_catches_a_direct_import_of_the_design_from_the_check(tmp_path):
    package = _plant(
        tmp_path,
        {
            "__init__.py": "",
            "gate/__init__.py": "",
            "gate/gate.py": "def figures():\n    import tuner.model.evaluate\n",
            "model/__init__.py": "",
            "model/evaluate.py": "",
        },
    )
    graph = import_graph(package)
    assert layer_violations(graph) == {("tuner.gate.gate", "tuner.model.evaluate")}
    assert check_reaches(graph) == {"tuner.gate.gate": {"tuner.model.evaluate"}}
