"""List the functions longer than a number of lines, longest first.

    .venv/bin/python tools/long_functions.py [--over N] [PATH ...]

A function's length is end_lineno - lineno + 1 of its `def` (decorators not counted, its
docstring and nested functions counted); methods and nested functions are listed on their
own too, named by their qualified name. PATH defaults to the package, certgrasp_ros/.
A function over 60 lines says why in a comment starting "# Over 60 lines:"
(test/test_function_lengths.py); --over 60 marks those that do not with "no reason".
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


REASON = "# Over 60 lines:"


def function_lengths(path: Path) -> list[tuple[int, str]]:
    """(lines, qualified name) of every function and method defined in one file."""
    return [(n, name) for n, name, _ in function_spans(path)]


def function_spans(path: Path) -> list[tuple[int, str, bool]]:
    """(lines, qualified name, whether it gives a REASON comment) of every function and
    method defined in one file."""
    text = path.read_text()
    lines = text.splitlines()
    tree = ast.parse(text, str(path))
    found = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = f"{prefix}{child.name}"
                body = lines[child.lineno - 1 : child.end_lineno]
                found.append(
                    (
                        child.end_lineno - child.lineno + 1,
                        name,
                        any(line.strip().startswith(REASON) for line in body),
                    )
                )
                visit(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return found


def long_functions(paths: list[Path], over: int) -> list[tuple[int, str, bool]]:
    """(lines, "file:qualified name", gives a reason) of the functions longer than `over`
    lines under `paths`, longest first; files named relative to the repository root when
    inside it."""
    files = sorted({f for p in paths for f in ([p] if p.is_file() else p.rglob("*.py"))})
    rows = []
    for f in files:
        shown = f.resolve().relative_to(ROOT) if f.resolve().is_relative_to(ROOT) else f
        rows += [(n, f"{shown}:{name}", why) for n, name, why in function_spans(f) if n > over]
    return sorted(rows, key=lambda row: (-row[0], row[1]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", type=Path, default=[ROOT / "certgrasp_ros"])
    parser.add_argument(
        "--over",
        type=int,
        default=80,
        metavar="N",
        help="list functions longer than N lines (default 80)",
    )
    args = parser.parse_args(argv)
    for p in args.paths:
        if not p.exists():
            print(f"long_functions: {p}: no such file or directory", file=sys.stderr)
            return 2
    for n, name, why in long_functions(args.paths, args.over):
        print(f"{n:5d}  {name}{'' if why or n <= 60 else '  (no reason)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
