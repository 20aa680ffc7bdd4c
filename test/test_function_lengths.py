"""No function in the package is over 80 lines, and one over 60 says why in a comment.

A function a reader has to scroll through mixes several jobs; the lengths are measured
from the source by tools/long_functions.py (end_lineno - lineno + 1 of each `def`).
"""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location(
    "long_functions", ROOT / "tools" / "long_functions.py"
)
long_functions = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(long_functions)

# Functions exempted by name while another change splits them (none now); a stale name
# fails the test.
ELSEWHERE: set[str] = set()


def test_lengths_are_counted_from_def_to_last_line_for_nested_functions_and_methods(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        "@decorator\n"
        "def outer():\n"  # line 2
        "    def inner():\n"
        "        return 1\n"  # inner: lines 3-4
        "    return inner\n"  # outer: lines 2-5
        "class K:\n"
        "    def method(self):\n"
        "        # Over 60 lines: a reason\n"
        "        pass\n"  # method: lines 7-9
    )
    assert long_functions.function_spans(src) == [
        (4, "outer", False),
        (2, "outer.inner", False),
        (3, "K.method", True),
    ]
    assert long_functions.long_functions([tmp_path], 2) == [
        (4, f"{src}:outer", False),
        (3, f"{src}:K.method", True),
    ]


@functools.cache
def package_functions() -> list[tuple[int, str, bool]]:
    """Every function of the package (lines, name, gives a reason), parsed once for the
    tests below: each of them reads the same tree."""
    return long_functions.long_functions([ROOT / "certgrasp_ros"], 0)


def test_no_function_is_over_80_lines():
    over = [(n, name) for n, name, _ in package_functions() if n > 80 and name not in ELSEWHERE]
    assert not over, f"functions over 80 lines (lines, name): {over}"


def test_a_function_over_60_lines_says_why():
    silent = [
        (n, name)
        for n, name, why in package_functions()
        if n > 60 and not why and name not in ELSEWHERE
    ]
    assert not silent, (
        f"functions over 60 lines without a '{long_functions.REASON}' "
        f"comment (lines, name): {silent}"
    )


def test_the_exceptions_still_exist():
    """A name left here after its function was renamed would excuse nothing, silently."""
    names = {name for _, name, _ in package_functions()}
    assert ELSEWHERE <= names, ELSEWHERE - names
