"""The README's Python example runs as written (so the user's first program does not rot)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks(text: str) -> list[str]:
    """The ```python fenced blocks of a Markdown text, in order."""
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_readme_has_one_python_example():
    assert len(python_blocks(README.read_text())) == 1


def test_readme_python_example_runs_and_certifies(capsys):
    (code,) = python_blocks(README.read_text())
    assert "api.plan(" in code  # the example shows the one planning entry point
    exec(compile(code, str(README), "exec"), {"__name__": "readme_example"})
    out = capsys.readouterr().out
    assert out.startswith("True"), out
    assert "Q0 theta range [deg]:" in out
