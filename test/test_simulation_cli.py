"""`certgrasp simulate` end to end on a small hand-made plan file."""

import json

import numpy as np
import pytest

from certgrasp_ros.cli.main import main

A, R = 0.02, 0.004
GRASP = np.array([[A + R, 0.01], [0.01, A + R], [-(A + R), -0.01], [-0.01, -(A + R)]])
NORMALS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


@pytest.fixture(scope="module")
def certified_square():
    """A squeeze from 2 mm outside a form-closure grasp: the verifier certifies it."""
    from certgrasp_ros.verifier import verify_plan

    wp = np.array([GRASP + f * 0.002 * NORMALS for f in (1.0, 0.6, 0.3, 0.1, 0.0)])
    cert = verify_plan([np.array([[-A, -A], [A, -A], [A, A], [-A, A]])], R, wp)
    assert cert.certified, cert.to_dict()["reasons"]
    return wp, cert.to_dict()


@pytest.fixture()
def plan_file(tmp_path, certified_square):
    wp, cert = certified_square
    data = {
        "format": "certgrasp-plan/1",
        "object": {"name": "square", "pieces": [[[-A, -A], [A, -A], [A, A], [-A, A]]]},
        "finger_radius": R, "goal": [0, 0, 0],
        "waypoints": wp.tolist(), "certificate": cert,
    }
    path = tmp_path / "square.json"
    path.write_text(json.dumps(data))
    return path


def test_json_summary_for_plan_and_baseline(plan_file, tmp_path, capsys):
    fig = tmp_path / "fig.png"
    code = main(["simulate", str(plan_file), "--samples", "2", "--seed", "4", "--baseline",
                 "--json", "--step-mm", "2", "-o", str(fig)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    names = [s["strategy"] for s in out["strategies"]]
    assert names == ["certified", "force-closure baseline"]
    assert all(s["runs"] == 2 for s in out["strategies"])
    assert out["q0_sampler"] == "verifier"
    assert out["strategies"][0]["success_rate"] == 1.0  # certified: every run reaches the goal
    assert out["strategies"][0]["max_penetration_m"] <= 1e-5
    assert fig.stat().st_size > 10_000


def test_box_sampler_and_searched_baseline(plan_file, capsys):
    code = main(["simulate", str(plan_file), "--samples", "2", "--q0", "box", "--baseline",
                 "--baseline-grasp", "both", "--json", "--step-mm", "2"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert [s["strategy"] for s in out["strategies"]] == [
        "certified", "force-closure baseline", "force-closure baseline (searched grasp)"]


def test_text_summary_names_success_rate(plan_file, capsys):
    assert main(["simulate", str(plan_file), "--samples", "1", "--q0", "box",
                 "--step-mm", "2"]) == 0
    out = capsys.readouterr().out
    assert "within 1 mm / 1 deg" in out and "L1 error median" in out


@pytest.mark.parametrize(
    "argv_tail, text",
    [
        (["--samples", "0"], "--samples"),
        (["-o", "fig.txt"], "-o"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(plan_file, capsys, argv_tail, text):
    assert main(["simulate", str(plan_file), *argv_tail]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and text in err[0]


def test_missing_and_broken_files_exit_2(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "nope.json")]) == 2
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    assert main(["simulate", str(broken)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("certgrasp simulate: error:") for line in err)
