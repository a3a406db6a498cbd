"""The layout rules of docs/architecture.md, checked on the source: which part may import which.

Imports are read with `ast` from every module of the installed tree (``vabench/``, ``adapters/``
installed as ``vabench.adapters``, ``metrics/`` as ``vabench.metrics``), including imports made
inside functions: a lazy import is still a dependency, it only moves the cost.
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

import pytest
import vabench.adapters
import vabench.metrics

import vabench

ROOTS = {
    "vabench": Path(vabench.__file__).parent,
    "vabench.adapters": Path(vabench.adapters.__file__).parent,
    "vabench.metrics": Path(vabench.metrics.__file__).parent,
}


def _modules() -> dict[str, Path]:
    out = {}
    for package, root in ROOTS.items():
        for path in root.rglob("*.py"):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([package, *parts])] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> list[tuple[str, int]]:
    """Every ``vabench…`` module ``name`` imports, as (module, line); ``from pkg import sub`` names
    the submodule when ``sub`` is one."""
    is_package = path.name == "__init__.py"
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.append((sub if sub in MODULES else target, node.lineno))
    return [(t, line) for t, line in found if t == "vabench" or t.startswith("vabench.")]


IMPORTS = {name: _imports(name, path) for name, path in MODULES.items()}


def part(module: str) -> str:
    """The part of the design a module belongs to: ``vabench.runner._log`` → ``vabench.runner``."""
    return ".".join(module.split(".")[:2])


def _offenders(sources: tuple[str, ...], forbidden: tuple[str, ...]) -> list[str]:
    """``file:line imports X`` for each module of the parts ``sources`` importing a ``forbidden`` part."""
    out = []
    for name, imports in IMPORTS.items():
        if part(name) not in sources:
            continue
        for target, line in imports:
            if any(target == f or target.startswith(f + ".") for f in forbidden):
                out.append(f"{MODULES[name]}:{line} imports {target}")
    return out


def test_nothing_outside_the_command_line_imports_it():
    outside = tuple(p for p in {part(m) for m in MODULES} if p not in ("vabench.cli", "vabench.__main__"))
    assert _offenders(outside, ("vabench.cli",)) == []


def test_adapters_import_no_reporting_judging_or_command_line_code():
    forbidden = ("vabench.cli", "vabench.leaderboard", "vabench.render", "vabench.judge")
    assert _offenders(("vabench.adapters",), forbidden) == []


def test_metrics_import_nothing_but_numpy_scipy_and_the_standard_library():
    allowed = {"numpy", "scipy", "__future__", "vabench"}
    stdlib = set(sys.stdlib_module_names)
    bad = []
    for name, path in MODULES.items():
        if part(name) != "vabench.metrics":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            heads = []
            if isinstance(node, ast.Import):
                heads = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                heads = [(node.module or "").split(".")[0]]
            bad += [f"{path}:{node.lineno} {h}" for h in heads if h not in allowed | stdlib]
        bad += [f"{path}:{line} {t}" for t, line in IMPORTS[name] if not t.startswith("vabench.metrics")]
    assert bad == []


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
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
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _graph(key) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = defaultdict(set)
    for name, imports in IMPORTS.items():
        for target, _ in imports:
            a, b = key(name), key(target)
            if a != b:
                graph[a].add(b)
    return graph


def test_the_parts_import_each_other_in_one_direction():
    """No two parts (vabench.runner, vabench.runlog, vabench.adapters, …) import each other,
    directly or through others."""
    assert _cycles(_graph(part)) == []


def test_no_module_imports_a_module_that_imports_it_back():
    """Within a part too: a package's ``__init__`` re-exporting its private modules is the one
    allowed way back up."""

    def module(name: str) -> str:
        return name

    graph = _graph(module)
    for name, path in MODULES.items():  # the package → its own submodules edges of __init__
        if path.name == "__init__.py":
            graph[name] = {t for t in graph.get(name, set()) if not t.startswith(name + ".")}
    assert _cycles(graph) == []


def test_the_checks_see_the_tree():
    """The rules above would pass vacuously on an empty scan; make sure they read the real tree."""
    assert {"vabench.cli", "vabench.runner", "vabench.adapters", "vabench.metrics"} <= {part(m) for m in MODULES}
    assert any(t.startswith("vabench.runner") for t, _ in IMPORTS["vabench.cli.run"])
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("name", ["vabench.cli", "vabench.leaderboard", "vabench.render", "vabench.judge"])
def test_a_planted_import_is_caught(name, monkeypatch):
    planted = dict(IMPORTS)
    planted["vabench.adapters.baselines"] = [*IMPORTS["vabench.adapters.baselines"], (name, 1)]
    monkeypatch.setattr(sys.modules[__name__], "IMPORTS", planted)
    assert _offenders(("vabench.adapters",), (name,)) != []
