"""Issue 19 item 1: nothing runs that is not certified. The verifier checks a plan's joint
trajectory by forward kinematics at every stream sample and names it by a digest; the
executor's check refuses any other trajectory (plain tests, no ROS graph)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from certgrasp_ros.api import certify_joint_trajectory
from certgrasp_ros.cli.main import main as cli_main
from certgrasp_ros.execution import (
    JointTrajectory,
    StreamSettings,
    TrajectoryStreamer,
    certification_problem,
    trajectory_digest,
    trajectory_from_plan,
)
from certgrasp_ros.execution.certified_trajectory import DIGEST_KEY, RATE_KEY, rate_divides
from certgrasp_ros.execution.limits import JointLimit, JointLimits
from certgrasp_ros.ros_messages import (
    certificate_msg,
    joint_trajectory_msg,
    status_values,
    time_msg,
    trajectory_from_msg,
)
from certgrasp_ros.verifier import verify_plan_dict
from certgrasp_ros.verifier.trajectory import check_plan_trajectory, stream_samples


@pytest.fixture(scope="module")
def yumi_plan() -> dict:
    """A certified pinwheel grasp of a 10 cm square with its YuMi trajectory (~1 s)."""
    from certgrasp_ros.robot.config import load_robot_config
    from certgrasp_ros.robot.demo_plans import pinwheel_plan
    from certgrasp_ros.robot.joint_trajectory import plan_joint_trajectory

    cfg = load_robot_config("yumi")
    plan = pinwheel_plan(half_size=0.05, finger_radius=cfg.finger_radius, along=0.03)
    plan["certificate"] = {"certified": True, "reasons": []}
    return plan_joint_trajectory(plan, cfg)


def forged(plan: dict, how: str) -> dict:
    out = copy.deepcopy(plan)
    jt = out["joint_trajectory"]
    j = jt["joint_names"].index("yumi_joint_1_r")
    points = jt["points"]
    if how == "offset":  # +0.3 rad on one joint after the first point
        for p in points[1:]:
            p["positions"][j] += 0.3
    elif how == "reversed":
        for p, q in zip(points, [p["positions"] for p in points][::-1], strict=True):
            p["positions"] = q
    elif how == "50 rad":
        points[len(points) // 2]["positions"][j] = 50.0
    return out


def run_verify(path, capsys) -> tuple[int, str]:
    rc = cli_main(["verify", str(path)])
    return rc, capsys.readouterr().out


@pytest.mark.parametrize("how", ["offset", "reversed", "50 rad"])
def test_issue19_item1_verify_refuses_a_forged_trajectory(yumi_plan, how, tmp_path, capsys):
    path = tmp_path / "forged.json"
    path.write_text(json.dumps(forged(yumi_plan, how)))
    rc, out = run_verify(path, capsys)
    assert rc == 1, out
    assert "NOT CERTIFIED" in out and "NO   trajectory matches fingers" in out
    assert "reason: the joint trajectory does not follow the certified finger paths: " in out
    assert "mm off the path" in out
    cert = verify_plan_dict(forged(yumi_plan, how))
    assert not cert.certified and cert.checks["trajectory_matches_fingers"] is False
    assert cert.to_dict()["trajectory"]["matches_fingers"] is False


def test_issue19_item1_verify_certifies_and_names_the_genuine_trajectory(
    yumi_plan, tmp_path, capsys
):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(yumi_plan))
    rc, out = run_verify(path, capsys)
    assert rc == 0, out
    assert "yes  trajectory matches fingers" in out
    traj = trajectory_from_plan(yumi_plan)
    cert = verify_plan_dict(yumi_plan).to_dict()
    assert cert["certified"] and cert["trajectory_matches_fingers"] is True
    entry = cert["trajectory"]
    assert entry["sha256"] == trajectory_digest(traj) and entry["sha256"] in out
    assert entry["rate_hz"] == 250.0 and entry["points"] == len(traj.times)
    assert entry["max_finger_error_m"] <= 1e-3  # the robot's position_tolerance
    # a plan without a joint trajectory is verified as before, without the check
    bare = {k: v for k, v in yumi_plan.items() if k != "joint_trajectory"}
    assert "trajectory_matches_fingers" not in verify_plan_dict(bare).to_dict()


def test_issue19_item1_every_streamed_reference_is_checked(yumi_plan):
    """The configurations checked are exactly the references the streamer sends, plus the
    trajectory's own points (no sample between them is left out)."""
    traj = trajectory_from_plan(yumi_plan)
    names = traj.joint_names
    limits = JointLimits({n: JointLimit(-100.0, 100.0, 1e3) for n in names})
    streamer = TrajectoryStreamer(traj, limits, StreamSettings(rate_hz=250.0))
    streamer.start(0.0)
    sent = [traj.start]
    while streamer.state.active:  # a mirror: the state is the previous reference
        sent.append(streamer.step(len(sent) / 250.0, 0.0, sent[-1]).positions)
    sent = sent[1 : streamer.streamed + 1]
    sampled = stream_samples(traj, 250.0)
    assert len(sent) == streamer.total == 250 + 1  # ~1 s at 250 Hz, the end point included
    assert len(sampled.times) <= len(sent) + len(traj.times)
    for q in sent:
        assert np.min(np.max(np.abs(sampled.positions - q), axis=1)) < 1e-12
    for q in traj.positions:
        assert np.min(np.max(np.abs(sampled.positions - q), axis=1)) == 0.0
    check = check_plan_trajectory(yumi_plan)
    assert check.matches and check.samples == 2 * len(sampled.times) - 1


def test_issue19_item1_finger_radius_and_robot_must_be_the_certified_ones(yumi_plan):
    thick = dict(yumi_plan, finger_radius=0.006)
    check = check_plan_trajectory(thick)
    assert not check.matches and "0.006 m fingers, yumi's are 0.004 m" in check.reason
    from certgrasp_ros.errors import InputError

    for robot in ("../config/yumi", "/tmp/robot.yaml", None, "no_such_robot"):
        with pytest.raises(InputError, match="robot"):
            check_plan_trajectory(dict(yumi_plan, robot=robot))


def test_issue19_item1_planning_folds_the_check_into_the_certificate(yumi_plan):
    plan = copy.deepcopy(yumi_plan)
    assert certify_joint_trajectory(plan) is None
    assert plan["certificate"]["certified"] and plan["certificate"]["trajectory_matches_fingers"]
    bad = forged(yumi_plan, "offset")
    reason = certify_joint_trajectory(bad)
    assert reason.startswith("the joint trajectory does not follow the certified finger paths")
    assert not bad["certificate"]["certified"] and reason in bad["certificate"]["reasons"]


def test_issue19_item1_digest_survives_the_message_and_names_one_trajectory(yumi_plan):
    traj = trajectory_from_plan(yumi_plan)
    digest = trajectory_digest(traj)
    back = trajectory_from_msg(joint_trajectory_msg(traj, time_msg(1_700_000_000_000_000_001)))
    assert trajectory_digest(back) == digest
    moved = traj.positions.copy()
    moved[3, 2] += 1e-12
    later = traj.times.copy()
    later[1:] += 1e-9
    names = (traj.joint_names[1], traj.joint_names[0], *traj.joint_names[2:])
    for other in (
        JointTrajectory(traj.joint_names, traj.times, moved),
        JointTrajectory(traj.joint_names, later, traj.positions),
        JointTrajectory(names, traj.times, traj.positions),
        JointTrajectory(traj.joint_names, traj.times[:-1], traj.positions[:-1]),
    ):
        assert trajectory_digest(other) != digest


def test_issue19_item1_executor_check_refuses_what_the_certificate_does_not_name(yumi_plan):
    traj = trajectory_from_plan(yumi_plan)
    plan = copy.deepcopy(yumi_plan)
    certify_joint_trajectory(plan)
    values = status_values(certificate_msg(plan, time_msg(0)))
    assert values[DIGEST_KEY] == trajectory_digest(traj) and values[RATE_KEY] == "250.0"
    assert certification_problem(traj, values, 250.0) is None
    assert certification_problem(traj, values, 125.0) is None  # every 2nd certified sample
    other = trajectory_from_plan(forged(yumi_plan, "offset"))
    problem = certification_problem(other, values, 250.0)
    assert problem.startswith("the trajectory is not the one certified: its sha256 ")
    assert "the certificate names no trajectory" in certification_problem(
        traj, {"certificate.certified": "true"}, 250.0
    )
    assert "would send references it did not check" in certification_problem(traj, values, 100.0)


def test_rate_divides():
    assert rate_divides(250.0, 250.0) and rate_divides(250.0, 125.0) and rate_divides(250, 50)
    assert not rate_divides(250.0, 100.0) and not rate_divides(250.0, 500.0)
    assert not rate_divides(float("nan"), 250.0) and not rate_divides(250.0, 0.0)


@pytest.mark.parametrize(
    ("trajectory", "robot", "needle"),
    [
        ("yes", "yumi", "joint_trajectory must be an object"),
        (
            {"joint_names": ["a"], "points": [{"positions": ["x"], "time_from_start": 0}]},
            "yumi",
            "point is malformed",
        ),
        ({"joint_names": [], "points": []}, "yumi", "no joint names"),
        (None, "../../tmp/robot", None),  # no trajectory: the robot is not read
        ("keep", "../../tmp/robot", "not the name of a shipped robot configuration"),
    ],
)
def test_issue19_item1_a_malformed_trajectory_is_one_line_exit_2(
    yumi_plan, trajectory, robot, needle, tmp_path, capsys
):
    plan = dict(yumi_plan, robot=robot)
    if trajectory != "keep":
        plan["joint_trajectory"] = trajectory
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))
    rc = cli_main(["verify", str(path)])
    err = capsys.readouterr().err
    if needle is None:
        assert rc == 0 and err == ""
    else:
        assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1, err
