"""`certgrasp plan` end to end: certified plans (verified independently), plain failures."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

from certgrasp_ros.api import WIDEST_FIRST
from certgrasp_ros.cli.main import main
from certgrasp_ros.plan_file import load_plan
from certgrasp_ros.planner import trajectory_cost
from certgrasp_ros.verifier import verify_plan


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "certgrasp_ros.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def run_in_process(capsys, *args: str) -> tuple[int, str, str]:
    """`certgrasp ARGS` through the CLI's `main`, without a process per case: (exit code,
    stdout, stderr). argparse's exit is the code a shell would see; a warning, which
    `certgrasp` would print as a line of its own, is added to stderr."""
    capsys.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = exc.code
    out, err = capsys.readouterr()
    err += "".join(f"warning: {w.category.__name__}: {w.message}\n" for w in caught)
    return code, out, err


@pytest.fixture(scope="module")
def square_plan(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "square.json"
    proc = run("plan", "square", "--theta", "15", "--out", str(out), "--json")
    return proc, out


@pytest.mark.slow
def test_square_is_certified_and_the_file_follows_the_contract(square_plan):
    proc, out = square_plan
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["certified"] is True
    plan = load_plan(out)
    assert plan["certificate"]["certified"] is True
    lo, hi = plan["certificate"]["q0"]["theta_range_deg"]
    assert lo <= -15.0 + 1e-6 and hi >= 15.0 - 1e-6
    for key in ("solver", "status", "solve_time_s", "binaries", "constraints", "cost"):
        assert key in plan["solver"]
    assert len(plan["waypoints"]) == 5 and len(plan["waypoints"][0]) == 4
    assert len(plan["limit_orientations"]) == 5


def test_reported_cost_is_the_papers_cost_of_the_returned_waypoints(square_plan):
    _, out = square_plan
    plan = load_plan(out)
    w = np.asarray(plan["waypoints"])
    acc = w[2:] - 2 * w[1:-1] + w[:-2]
    assert plan["solver"]["cost"] == pytest.approx(float(np.sum(acc**2)), rel=1e-12)
    assert plan["solver"]["cost"] == pytest.approx(trajectory_cost(w), rel=1e-12)
    polished = {"proxqp": "PROXQP_SOLVED", "highs": "Optimal"}
    assert plan["solver"]["qp_status"] == polished[plan["solver"]["qp_solver"]]


def test_the_certificate_is_the_verifiers_own(square_plan):
    _, out = square_plan
    plan = load_plan(out)
    cert = verify_plan(plan["object"]["pieces"], plan["finger_radius"], plan["waypoints"])
    assert cert.certified


@pytest.mark.slow
def test_t_shape_is_certified(tmp_path):
    out = tmp_path / "T.json"
    proc = run("plan", "T", "--theta", "10", "--time-limit", "120", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "CERTIFIED" in proc.stdout
    assert load_plan(out)["certificate"]["certified"] is True


@pytest.mark.slow
def test_more_than_four_fingers_are_certified(tmp_path):
    """Five fingers, two on one facet of the square (every MIP was infeasible until the
    loop's sector layouts could put the first witness below the goal)."""
    out = tmp_path / "square5.json"
    proc = run(
        "plan", "square", "--fingers", "5", "--theta", "10", "--steps", "4", "--out", str(out)
    )
    assert proc.returncode == 0, proc.stderr
    plan = load_plan(out)
    assert np.asarray(plan["waypoints"]).shape == (4, 5, 2)
    cert = verify_plan(plan["object"]["pieces"], plan["finger_radius"], plan["waypoints"])
    assert cert.certified


@pytest.mark.slow
def test_the_thin_bar_is_certified_with_six_fingers(tmp_path):
    """A 12 x 1.5 cm bar: its 6-finger cage is capped only by a triangulation across the
    bar's diagonal (no fan of one finger's C-obstacle covers it, test_cap_covers)."""
    out = tmp_path / "bar.json"
    proc = run("plan", "thin_bar", "--fingers", "6", "--theta", "7.5", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    plan = load_plan(out)
    assert np.asarray(plan["waypoints"]).shape == (5, 6, 2)
    cert = verify_plan(plan["object"]["pieces"], plan["finger_radius"], plan["waypoints"])
    assert cert.certified
    lo, hi = cert.to_dict()["q0"]["theta_range_deg"]
    assert lo <= -7.5 + 1e-6 and hi >= 7.5 - 1e-6


def test_two_fingers_cannot_give_form_closure(capsys):
    code, _, err = run_in_process(capsys, "plan", "square", "--fingers", "2")
    assert code == 2  # bad input, as --fingers 9
    assert "at least 4 fingers" in err
    assert len(err.strip().splitlines()) == 1  # no narrower range tried: no MIP was


@pytest.mark.slow
def test_without_theta_the_widest_range_that_certifies_is_planned(tmp_path):
    """The square on YuMi with 4 steps: +-22.5 deg is infeasible for its grippers, so a
    narrower range of WIDEST_FIRST is planned and the wider ones are named with reasons."""
    out = tmp_path / "square_yumi.json"
    proc = run("plan", "square", "--robot", "yumi", "--steps", "4", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    theta = report["theta_deg"]
    wider = report["wider_ranges_not_certified"]
    assert [w["theta_deg"] for w in wider] == [t for t in WIDEST_FIRST if t > theta]
    assert wider and all(w["reason"] for w in wider)
    plan = load_plan(out)
    lo, hi = plan["certificate"]["q0"]["theta_range_deg"]
    assert lo <= -theta + 1e-6 and hi >= theta - 1e-6
    assert plan["joint_trajectory"]["points"]
    assert verify_plan(plan["object"]["pieces"], plan["finger_radius"], plan["waypoints"]).certified


@pytest.mark.slow
def test_an_explicit_theta_is_the_only_range_planned():
    proc = run("plan", "square", "--robot", "yumi", "--steps", "4", "--theta", "22.5", "--json")
    assert proc.returncode == 1
    report = json.loads(proc.stdout)
    assert report["theta_deg"] == 22.5 and report["wider_ranges_not_certified"] == []
    assert not report["certified"] and report["reason"]


def test_fingers_too_fat_to_fit_fail_with_a_reason(capsys):
    # 4.5 cm fingers: two of them never fit on one 10 cm side of the triangle, and a
    # triangle needs two fingers on one side for form closure
    code, _, err = run_in_process(capsys, "plan", "triangle", "--finger-radius", "0.045")
    assert code == 1
    assert "contacts do not fit" in err


BOX = (-0.005, 0.005, -0.005, 0.005, -15.0, 15.0)  # m, m, m, m, deg, deg


@pytest.mark.slow
def test_a_requested_q0_box_is_planned_for_and_verified(square_plan, tmp_path):
    """±5 mm × ±15°: the plain plan's Q0 does not hold it, the plan asked for it does."""
    _, plain = square_plan
    plan = load_plan(plain)
    assert not verify_plan(
        plan["object"]["pieces"], plan["finger_radius"], plan["waypoints"], q0_box=BOX
    ).certified
    out = tmp_path / "boxed.json"
    proc = run(
        "plan", "square", "--theta", "15", "--q0=" + ",".join(map(str, BOX)), "--out", str(out)
    )
    assert proc.returncode == 0, proc.stderr
    cert = load_plan(out)["certificate"]
    assert cert["q0_holds_box"] is True
    assert cert["q0"]["required_box"] == {
        "x": [-0.005, 0.005],
        "y": [-0.005, 0.005],
        "theta_deg": [-15.0, 15.0],
    }
    boxed = load_plan(out)
    assert verify_plan(
        boxed["object"]["pieces"], boxed["finger_radius"], boxed["waypoints"], q0_box=BOX
    ).certified


@pytest.mark.parametrize(
    "args",
    [
        ("plan", "no_such_object"),
        ("plan", "square", "--theta", "-5"),
        ("plan", "square", "--finger-radius", "-0.01"),
        ("plan", "square", "--q0", "1,2,3"),
        ("plan", "square", "--q0=-0.001,0.001,-0.001,0.001,-20,5", "--theta", "15"),
        ("plan", "square", "--solver", "cplex"),
        ("plan", "square", "--fingers", "40"),  # (N-1)! loop orders: would run for hours
    ],
)
def test_bad_input_exits_2_with_one_line(args, capsys):
    code, _, err = run_in_process(capsys, *args)
    assert code == 2
    assert len(err.strip().splitlines()) == 1


def test_bad_input_through_the_real_entry_point_exits_2_with_one_line():
    """The in-process cases above in `certgrasp`'s own process once: its imports, its
    exit code and everything it prints on stderr."""
    proc = run("plan", "square", "--theta", "-5")
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
