"""The package's modules import each other without a cycle.

A cycle hides in lazy imports (an `import` inside a function runs late, so the interpreter
does not complain), yet it still ties two modules together: neither can be read, tested or
moved without the other. The graph is built from the source with `ast`, every `import`
statement counted wherever it stands (module level, functions, `if` blocks); relative
imports are resolved, and `from certgrasp_ros.x import y` is an edge to `certgrasp_ros.x`
and, when `y` is a submodule, to `certgrasp_ros.x.y` as well. A package's `__init__.py` is
the node of the package's own name. Imports through `importlib` with a computed name (the
CLI's verb discovery, the bag recorder's message types) are not seen: they name no module
in the source.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "certgrasp_ros"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE


def module_files(root: Path = ROOT, package: str = PACKAGE) -> dict[str, Path]:
    """Dotted module name -> source file, for every .py file under `root`."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = [package, *path.relative_to(root).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def imported_modules(tree: ast.AST, name: str, is_package: bool, known: set[str]) -> set[str]:
    """The modules in `known` that module `name` imports anywhere in `tree`."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.add(target)
            found.update(f"{target}.{alias.name}" for alias in node.names)
    return {m for m in found if m in known and m != name}


def import_graph(root: Path = ROOT, package: str = PACKAGE) -> dict[str, set[str]]:
    """Module -> the package modules it imports."""
    files = module_files(root, package)
    known = set(files)
    return {
        name: imported_modules(
            ast.parse(path.read_text(), str(path)), name, path.name == "__init__.py", known
        )
        for name, path in files.items()
    }


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as [a, b, ..., a], or None; depth-first, iterative (no recursion
    limit), visiting modules and their imports in sorted order so the answer is stable."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for start in sorted(graph):
        if start in state:
            continue
        path = [start]
        stack = [iter(sorted(graph.get(start, ())))]
        state[start] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph.get(nxt, ()))))
    return None


def test_find_cycle_on_hand_made_graphs():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b", "c"}, "b": {"d"}, "c": {"d"}, "d": set()}) is None  # diamond
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    # The cycle is found behind an acyclic prefix and named from where it closes.
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"d"}, "d": {"b"}}) == ["b", "c", "d", "b"]
    assert find_cycle({"x": {"x"}}) == ["x", "x"]
    # Edges to modules outside the graph are ignored, not errors.
    assert find_cycle({"a": {"numpy"}}) is None


def test_import_graph_resolves_relative_lazy_and_submodule_imports(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from .leaf import f\n")
    (pkg / "sub" / "leaf.py").write_text("def f():\n    from ..top import g\n    return g\n")
    (pkg / "top.py").write_text("from pkg import sub\nimport numpy\n")
    (pkg / "other.py").write_text("from pkg.sub import leaf\n")
    graph = import_graph(pkg, "pkg")
    assert graph == {
        "pkg": set(),
        "pkg.sub": {"pkg.sub.leaf"},
        "pkg.sub.leaf": {"pkg.top"},  # lazy, relative, two levels up
        "pkg.top": {"pkg", "pkg.sub"},  # `from pkg import sub`: sub is a module
        "pkg.other": {"pkg.sub", "pkg.sub.leaf"},
    }
    assert find_cycle(graph) == ["pkg.sub", "pkg.sub.leaf", "pkg.top", "pkg.sub"]


def test_package_has_no_import_cycle():
    graph = import_graph()
    assert len(graph) > 50  # the package was found, not an empty directory
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])
