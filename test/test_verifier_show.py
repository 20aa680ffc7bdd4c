"""certgrasp show: writes a picture for certified and failing plans; bad input exits 2."""

import json
from pathlib import Path

import pytest

from certgrasp_ros.cli.main import main as cli

PLANS = Path(__file__).parent / "data" / "plans"


@pytest.mark.slow
def test_show_writes_png_for_certified_and_failed_plans(tmp_path, capsys):
    for name in ("square_pinwheel_radius.json", "square_pinwheel_far.json"):
        out = tmp_path / (name + ".png")
        assert (
            cli(["show", str(PLANS / name), "-o", str(out), "--samples", "10", "--dtheta", "1"])
            == 0
        )
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert out.stat().st_size > 20_000


def test_show_uses_stored_certificate(tmp_path):
    plan = json.loads((PLANS / "square_pinwheel_far.json").read_text())
    plan["certificate"] = {"certified": False, "reasons": ["stored reason"], "q0": {}}
    src = tmp_path / "p.json"
    src.write_text(json.dumps(plan))
    assert cli(["show", str(src), "-o", str(tmp_path / "p.png")]) == 0


def test_show_bad_input_is_one_line_exit_2(tmp_path, capsys):
    assert cli(["show", str(tmp_path / "none.json"), "-o", str(tmp_path / "x.png")]) == 2
    assert (
        cli(
            [
                "show",
                str(PLANS / "square_pinwheel.json"),
                "-o",
                str(tmp_path / "missing_dir" / "x.png"),
            ]
        )
        == 2
    )
    assert cli(["show", str(PLANS / "square_pinwheel.json"), "-o", str(tmp_path / "x.txt")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 3 and all(
        line.startswith("certgrasp show: error:") for line in err.splitlines()
    )
