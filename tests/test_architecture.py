"""The module map of ``docs/architecture.md`` holds: floors, no upward import, no cycle.

The floors are read from the document itself (its "Module map" table), so the map
cannot drift from the code: a module on no floor, an import of a higher floor (or of
another entry on the same floor), an import cycle, and a module over the line limit
that the "Longer modules" table does not list all fail here. Imports are found with
:mod:`ast`: every ``import`` / ``from ... import`` statement anywhere in a module
(function bodies included, relative imports resolved), ``importlib.import_module``
of a constant name, and the package ``__init__`` modules that importing a submodule
runs.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterable, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "robofdc"
DOC = ROOT / "docs" / "architecture.md"
#: Most lines a module of ``src/`` may have unless ``docs/architecture.md`` says why.
MAX_LINES = 500


# --- reading the code and the document ---------------------------------------------------

def package_modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of the package."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _section(text: str, heading: str) -> list[str]:
    """The lines under ``heading`` up to the next heading of the same or a higher level."""
    lines = text.splitlines()
    level = len(heading) - len(heading.lstrip("#"))
    start = lines.index(heading) + 1
    out = []
    for line in lines[start:]:
        m = re.match(r"(#+) ", line)
        if m and len(m.group(1)) <= level:
            break
        out.append(line)
    return out


def read_floors(text: str) -> dict[str, int]:
    """Map entry (module or package name) -> floor, from the "Module map" table."""
    floors: dict[str, int] = {}
    for line in _section(text, "## Module map"):
        m = re.match(r"\|\s*(\d+)\s*\|([^|]*)\|", line)
        if not m:
            continue
        for name in re.findall(r"`([^`]+)`", m.group(2)):
            assert name not in floors, f"{name} is on two floors of the module map"
            floors[name] = int(m.group(1))
    assert floors, "no module map table found in docs/architecture.md"
    return floors


def read_long_modules(text: str) -> set[str]:
    """Paths (relative to the repository) listed under "Longer modules"."""
    out = set()
    for line in _section(text, "### Longer modules"):
        m = re.match(r"\|\s*`([^`]+\.py)`\s*\|", line)
        if m:
            out.add(m.group(1))
    return out


def entry_of(module: str, floors: Mapping[str, int]) -> str | None:
    """The map entry a module is on: itself, or the innermost listed package holding it
    (the root package's entry covers its ``__init__`` only)."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        name = ".".join(parts[:k])
        if name in floors and (k == len(parts) or k > 1):
            return name
    return None


def _resolve(name: str, modules: Iterable[str]) -> str | None:
    """The longest known module that ``name`` is or lies in (None outside the package)."""
    known = set(modules)
    while name:
        if name in known:
            return name
        name = name.rpartition(".")[0]
    return None


def _dynamic_target(call: ast.Call) -> str | None:
    """The module name of ``importlib.import_module(...)`` / ``__import__(...)``: a
    constant, or the constant head of an f-string; ``"?"`` when not written as one."""
    func = call.func
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
    if name not in ("import_module", "__import__") or not call.args:
        return None
    arg = call.args[0]
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        return arg.value
    if isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant):
        return str(arg.values[0].value).rstrip(".")
    return "?"


def imports_of(module: str, source: str, is_package: bool, modules: Iterable[str]
               ) -> tuple[set[str], list[str]]:
    """Package modules imported by ``module`` and the dynamic imports it cannot check.

    ``from p import x`` counts as an import of the submodule ``p.x`` when there is one,
    else of ``p``. Importing ``a.b.c`` also runs ``a/__init__`` and ``a/b/__init__``:
    those packages count as imported unless ``module`` is inside them.
    """
    modules = set(modules)
    tree = ast.parse(source)
    base_pkg = module if is_package else module.rpartition(".")[0]
    targets: set[str] = set()
    unchecked: list[str] = []
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base_pkg.split(".")
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                     for a in node.names]
        elif isinstance(node, ast.Call):
            target = _dynamic_target(node)
            if target == "?":
                unchecked.append(f"{module}: line {node.lineno}")
            elif target:
                names = [target]
        for name in names:
            found = _resolve(name, modules)
            if found is None:
                continue
            targets.add(found)
            parts = found.split(".")
            for k in range(1, len(parts)):  # the packages whose __init__ this runs
                pkg = ".".join(parts[:k])
                if pkg in modules and not (module == pkg or module.startswith(pkg + ".")):
                    targets.add(pkg)
    targets.discard(module)
    return targets, unchecked


def import_graph(package: Path = PACKAGE) -> tuple[dict[str, set[str]], list[str]]:
    """Module -> imported package modules, and the imports that cannot be checked."""
    mods = package_modules(package)
    graph, unchecked = {}, []
    for name, path in mods.items():
        graph[name], bad = imports_of(name, path.read_text(), path.name == "__init__.py",
                                      mods)
        unchecked += bad
    return graph, unchecked


# --- the checks --------------------------------------------------------------------------

def unmapped(graph: Mapping[str, set[str]], floors: Mapping[str, int]) -> list[str]:
    return sorted(m for m in graph if entry_of(m, floors) is None)


def stale_entries(graph: Mapping[str, set[str]], floors: Mapping[str, int]) -> list[str]:
    return sorted(e for e in floors if e not in graph)


def violations(graph: Mapping[str, set[str]], floors: Mapping[str, int]) -> list[str]:
    """Imports of a higher floor, or of another entry on the same floor."""
    out = []
    for a, targets in sorted(graph.items()):
        ea = entry_of(a, floors)
        for b in sorted(targets):
            eb = entry_of(b, floors)
            if ea is None or eb is None or ea == eb:
                continue
            if floors[eb] >= floors[ea]:
                out.append(f"{a} (floor {floors[ea]}) imports {b} (floor {floors[eb]})")
    return out


def find_cycle(graph: Mapping[str, Iterable[str]]) -> list[str] | None:
    """One import cycle ``[m0, m1, ..., m0]``, or None (iterative depth-first search)."""
    WHITE, GREY, BLACK = 0, 1, 2
    colour = {m: WHITE for m in graph}
    for root in sorted(graph):
        if colour[root] != WHITE:
            continue
        stack = [(root, iter(sorted(graph[root])))]
        path = [root]
        colour[root] = GREY
        while stack:
            node, children = stack[-1]
            for child in children:
                if child not in colour:
                    continue
                if colour[child] == GREY:
                    return path[path.index(child):] + [child]
                if colour[child] == WHITE:
                    colour[child] = GREY
                    path.append(child)
                    stack.append((child, iter(sorted(graph[child]))))
                    break
            else:
                colour[node] = BLACK
                path.pop()
                stack.pop()
    return None


def line_problems(package: Path, listed: set[str], root: Path = ROOT,
                  limit: int = MAX_LINES) -> list[str]:
    out = []
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        n = len(path.read_text().splitlines())
        if n > limit and rel not in listed:
            out.append(f"{rel}: {n} lines (> {limit}) and not under 'Longer modules'")
        if n <= limit and rel in listed:
            out.append(f"{rel}: {n} lines, back under {limit}: remove it from 'Longer modules'")
    for rel in sorted(listed):
        if not (root / rel).is_file():
            out.append(f"{rel}: under 'Longer modules' but no such file")
    return out


# --- the package as it is ----------------------------------------------------------------

@pytest.fixture(scope="module")
def doc() -> str:
    return DOC.read_text()


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_every_module_is_on_a_floor(graph, doc):
    floors = read_floors(doc)
    assert unmapped(graph[0], floors) == []
    assert stale_entries(graph[0], floors) == []


def test_no_import_of_a_higher_floor(graph, doc):
    assert violations(graph[0], read_floors(doc)) == []


def test_no_import_cycle(graph):
    assert find_cycle(graph[0]) is None


def test_dynamic_imports_are_checkable(graph):
    assert graph[1] == []


def test_modules_within_the_line_limit_or_documented(doc):
    assert line_problems(PACKAGE, read_long_modules(doc)) == []


# --- the checks catch what they should ---------------------------------------------------

MODS = {"robofdc", "robofdc.errors", "robofdc.low", "robofdc.high", "robofdc.pkg",
        "robofdc.pkg.a", "robofdc.pkg.b"}
FLOORS = {"robofdc": 0, "robofdc.errors": 0, "robofdc.low": 1, "robofdc.pkg": 2,
          "robofdc.high": 3}


def _imports(module, source, is_package=False):
    return imports_of(module, source, is_package, MODS)[0]


def test_imports_found_in_functions_from_imports_and_relative_ones():
    src = ("import os\nfrom robofdc import errors\n"
           "def f():\n    from robofdc.pkg import a\n    from . import low\n")
    assert _imports("robofdc.high", src) == {"robofdc.errors", "robofdc.pkg.a",
                                              "robofdc.low", "robofdc.pkg"}
    assert _imports("robofdc.pkg.b", "from .a import x\nfrom .. import low\n") == \
        {"robofdc.pkg.a", "robofdc.low"}
    assert _imports("robofdc.pkg", "from robofdc.pkg.a import x\n", True) == {"robofdc.pkg.a"}


def test_dynamic_imports_resolved_or_reported():
    src = ("import importlib\nimportlib.import_module('robofdc.high')\n"
           "importlib.import_module(f'robofdc.pkg.{n}')\nimportlib.import_module(name)\n")
    targets, unchecked = imports_of("robofdc.low", src, False, MODS)
    assert targets == {"robofdc.high", "robofdc.pkg"}
    assert unchecked == ["robofdc.low: line 4"]


def test_upward_and_same_floor_imports_are_violations():
    graph = {"robofdc.low": {"robofdc.high"}, "robofdc.errors": {"robofdc"},
             "robofdc.pkg.a": {"robofdc.pkg.b", "robofdc.low"}, "robofdc.high": set()}
    assert violations(graph, FLOORS) == [
        "robofdc.errors (floor 0) imports robofdc (floor 0)",
        "robofdc.low (floor 1) imports robofdc.high (floor 3)"]


def test_unmapped_module_and_cycle_are_found():
    assert unmapped({"robofdc.new": set(), "robofdc.pkg.c": set()}, FLOORS) == ["robofdc.new"]
    assert entry_of("robofdc.pkg.c", FLOORS) == "robofdc.pkg"
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_long_module_must_be_listed(tmp_path):
    pkg = tmp_path / "src" / "robofdc"
    pkg.mkdir(parents=True)
    (pkg / "long.py").write_text("x = 1\n" * 3)
    assert line_problems(pkg, set(), tmp_path, limit=2) == [
        "src/robofdc/long.py: 3 lines (> 2) and not under 'Longer modules'"]
    assert line_problems(pkg, {"src/robofdc/long.py"}, tmp_path, limit=2) == []
    assert "back under" in line_problems(pkg, {"src/robofdc/long.py"}, tmp_path, limit=5)[0]
