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
        "finger_radius": R,
        "goal": [0, 0, 0],
        "waypoints": wp.tolist(),
        "certificate": cert,
    }
    path = tmp_path / "square.json"
    path.write_text(json.dumps(data))
    return path


ISSUE_KEYS = {"trials", "success_rate", "median_error_l1", "max_error_l1", "friction"}


def test_simulate_json_has_the_issue_keys_and_converges(plan_file, tmp_path, capsys):
    fig = tmp_path / "fig.png"
    code = main(
        [
            "simulate",
            str(plan_file),
            "--trials",
            "3",
            "--seed",
            "4",
            "--speed",
            "20",
            "--json",
            "-o",
            str(fig),
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert ISSUE_KEYS <= set(out)
    assert out["trials"] == 3 and out["friction"] == 0.0 and out["q0_sampler"] == "verifier"
    assert out["success_rate"] == 1.0  # certified: every trial reaches the goal
    assert out["max_error_l1"] < 0.05 and out["immobilised"] == 3
    assert fig.stat().st_size > 10_000


def test_simulate_with_friction_and_box_sampler(plan_file, capsys):
    code = main(
        [
            "simulate",
            str(plan_file),
            "--trials",
            "2",
            "--q0",
            "box",
            "--friction",
            "0.2",
            "--speed",
            "20",
            "--json",
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["friction"] == 0.2 and out["trials"] == 2


def test_simulate_text_summary_names_success_rate(plan_file, capsys):
    assert main(["simulate", str(plan_file), "--trials", "1", "--q0", "box"]) == 0
    out = capsys.readouterr().out
    assert "within 2 mm / 1 deg" in out and "L1 error (mm + deg) median" in out


@pytest.mark.slow
def test_compare_json_has_both_strategies_from_the_same_poses(plan_file, tmp_path, capsys):
    fig = tmp_path / "compare.png"
    code = main(
        [
            "compare",
            "--plan",
            str(plan_file),
            "--trials",
            "2",
            "--speed",
            "20",
            "--json",
            "-o",
            str(fig),
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert ISSUE_KEYS <= set(out["certified"]) and ISSUE_KEYS <= set(out["baseline"])
    assert out["certified"]["trials"] == out["baseline"]["trials"] == 2
    assert out["certified"]["success_rate"] == 1.0
    assert fig.stat().st_size > 10_000
    fingers = out["baseline_fingers_m"]  # the searched grasp, not the plan's own contacts
    plan = json.loads(plan_file.read_text())
    assert len(fingers) == len(plan["waypoints"][-1])
    assert not np.allclose(sorted(fingers), sorted(plan["waypoints"][-1]), atol=1e-3)


def test_compare_can_sample_the_certificates_box(plan_file, capsys):
    assert (
        main(
            [
                "compare",
                "--plan",
                str(plan_file),
                "--trials",
                "2",
                "--speed",
                "20",
                "--q0",
                "box",
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["q0_sampler"] == "box" and out["certified"]["trials"] == 2
    assert (
        main(["compare", "--plan", str(plan_file), "--trials", "1", "--speed", "20", "--q0", "box"])
        == 0
    )
    text = capsys.readouterr().out
    assert "1 initial poses from the certificate's Q0 box" in text
    assert "baseline final fingers (mm): (" in text


@pytest.mark.parametrize(
    "argv_tail, text",
    [
        (["--trials", "0"], "--trials"),
        (["--friction", "-0.1"], "--friction"),
        (["--speed", "0"], "--speed"),
        (["-o", "fig.txt"], "-o"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(plan_file, capsys, argv_tail, text):
    assert main(["simulate", str(plan_file), *argv_tail]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and text in err[0]


@pytest.mark.parametrize(
    "argv, text",
    [
        (["compare"], "OBJECT"),
        (["compare", "no_such_object"], "no_such_object"),
        (["compare", "T", "--plan", "PLAN"], "PLAN"),
    ],
)
def test_compare_bad_input_exit_2_with_one_line(capsys, argv, text):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("certgrasp compare: error:") and text in err[0]


def test_compare_plan_for_another_object_is_refused(plan_file, capsys):
    assert main(["compare", "T", "--plan", str(plan_file)]) == 2
    assert "'square', not 'T'" in capsys.readouterr().err


def test_missing_and_broken_files_exit_2(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "nope.json")]) == 2
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    assert main(["simulate", str(broken)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("certgrasp simulate: error:") for line in err)


def test_bench_simulate_row_reports_the_success_rate(plan_file, monkeypatch):
    import certgrasp_ros.cli.bench as bench

    monkeypatch.setattr(bench, "SIM_TRIALS", 2)
    row = bench.simulate_row(json.loads(plan_file.read_text()), "square")
    assert row["trials"] == 2 and row["success_rate"] == 1.0 and row["immobilised"] == 2
    text = bench._row_text(
        {
            "object": "square",
            "certified": True,
            "time_to_certified_s": 1.0,
            "total_time_s": 1.0,
            "cost": 1e-4,
            "theta_range_deg": [-10, 10],
            "inner_box": None,
            "binaries": 10,
            "simulation": row,
        }
    )
    assert text.endswith("simulated 100% of 2")


def test_compare_plans_the_object_as_plan_does_at_22_5_deg_by_default(capsys, monkeypatch):
    """OBJECT is planned at plan's first range, +-22.5 deg, unless --theta says otherwise;
    a plan the planner does not certify ends the comparison with its reason (exit 1)."""
    import math

    import certgrasp_ros.planner as planner

    asked = []

    def plan_grasp(obj, options):
        asked.append(math.degrees(options.theta))
        return planner.PlanResult(False, None, [], None, {}, [], "no plan (test)", None, 0.0, 0.004)

    monkeypatch.setattr(planner, "plan_grasp", plan_grasp)
    assert main(["compare", "square"]) == 1
    assert main(["compare", "square", "--theta", "15"]) == 1
    assert asked == pytest.approx([22.5, 15.0])
    err = capsys.readouterr().err
    assert "square at +-22.5 deg: no plan (test)" in err
