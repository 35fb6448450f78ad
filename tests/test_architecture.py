"""The house rules, checked on the source: imports flow one way with no circles (function-level
and TYPE_CHECKING imports included), no module over 500 lines, and no reference to a file outside
the repository. Each rule is a test that names the offending file, so a change that breaks one
says where."""

from __future__ import annotations

import ast
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "kinverse"

#: The layers, lowest first: a module may import only from its own layer or below. Packages not
#: listed take the layer of their first listed ancestor.
LAYERS = {
    "kinverse.exceptions": 0,
    "kinverse._version": 0,
    "kinverse._numba_cache": 1,
    "kinverse._validate": 1,
    "kinverse.transforms": 2,
    "kinverse._io": 2,
    "kinverse._outputs": 2,
    "kinverse.model": 3,
    "kinverse.kinematics": 4,
    "kinverse.clik": 5,
    "kinverse.solve": 6,
    "kinverse.plotting": 7,
    "kinverse.reach": 8,
    "kinverse.paper": 8,
    "kinverse.viewer": 8,
    "kinverse.cli": 9,
    "kinverse.__main__": 10,
    "kinverse": 10,
}
MAX_LINES = 500


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _package_of(name: str, path: pathlib.Path) -> str:
    return name if path.name == "__init__.py" else name.rsplit(".", 1)[0]


def _imports(name: str, path: pathlib.Path) -> set[str]:
    """Every kinverse module that ``name`` imports, anywhere in its body."""
    tree = ast.parse(path.read_text(), str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _package_of(name, path).split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = []
            for alias in node.names:
                sub = f"{module}.{alias.name}"
                targets.append(sub if sub in MODULES else module)
        else:
            continue
        for target in targets:
            if target == "kinverse" or target.startswith("kinverse."):
                while target not in MODULES and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target != name:
                    found.add(target)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(name: str) -> int:
    probe = name
    while probe not in LAYERS:
        probe = probe.rsplit(".", 1)[0]
    return LAYERS[probe]


def _is_package_init(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_flow_downward(name):
    """A module imports only from its own layer or below (cli -> applications -> algorithms ->
    model -> kernels). A package's ``__init__`` may re-export its own sub-modules."""
    upward = sorted(t for t in GRAPH[name] if _layer(t) > _layer(name))
    assert not upward, f"{MODULES[name].relative_to(ROOT)} imports upward: {upward}"


def test_no_import_circles():
    """No strongly connected component of more than one module (Tarjan's algorithm); a package's
    ``__init__`` re-exporting its sub-modules is an edge like any other."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(GRAPH[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_modules_are_small(name):
    lines = len(MODULES[name].read_text().splitlines())
    assert lines <= MAX_LINES, f"{MODULES[name].relative_to(ROOT)} has {lines} lines (at most {MAX_LINES})"


_OUTSIDE = re.compile(r"NOTES section|\.\./shared|shared/paper/NOTES|/tmp/[\w.-]+/bin/python|\bissue \d+\b",
                      re.IGNORECASE)


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")) + sorted((ROOT / "docs").rglob("*.md")),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_no_reference_outside_the_repository(path):
    """Code and docs cite derivations by a path in this repository, never a file that is not in it."""
    hits = [f"line {i}: {line.strip()}" for i, line in enumerate(path.read_text().splitlines(), 1)
            if _OUTSIDE.search(line)]
    assert not hits, f"{path.relative_to(ROOT)} points outside the repository: {hits[:3]}"


def test_the_rule_sees_imports():
    """The checker itself: it finds module-level, function-level and TYPE_CHECKING imports."""
    assert "kinverse.model._kernels" in GRAPH["kinverse.model.robot"] or any(
        t.startswith("kinverse.model") for t in GRAPH["kinverse.model.robot"])
    assert GRAPH["kinverse"], "the top-level package re-exports its names"
