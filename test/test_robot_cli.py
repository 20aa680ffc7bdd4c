"""`certgrasp reach`: the real command line, its output and its failure modes."""

from __future__ import annotations

from certgrasp_ros.cli.main import main


def test_reach_writes_png(tmp_path, capsys):
    out = tmp_path / "reach.png"
    assert main(["reach", "--robot", "yumi", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    assert "right: area" in text and "left: area" in text and f"wrote {out}" in text


def test_reach_rejects_bad_input(tmp_path, capsys):
    assert main(["reach", "--robot", "r2d2", "-o", str(tmp_path / "x.png")]) == 2
    assert "unknown robot 'r2d2'" in capsys.readouterr().err
    assert main(["reach", "-o", str(tmp_path / "x.jpg")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "must end in .png" in err
