"""Robustness on the real graph: hardware lost mid-stream, bad bags, bad parameters.

(A flood of /plan_grasp requests and malformed planner parameters: test_ros_planner.py.)
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import (
    REPO,
    START,
    YUMI_JOINTS,
    certificate_naming,
    fixture_trajectory,
    publish_plan,
    set_remote_parameters,
    wait_for,
)
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from certgrasp_ros.ros_messages import status_values

pytestmark = pytest.mark.ros

BAG = REPO / "test" / "data" / "bags" / "fixture_square_joint_states"


def test_mock_hardware_killed_mid_stream_stops_the_executor(probe, node_procs, fixture_urdf):
    probe.subscribe(JointState, "/yumi/joint_command", 5000)
    probe.subscribe(DiagnosticArray, "/executor/status", 100)
    mock = node_procs(
        "mock_hardware_node",
        {"mode": "mirror", "joint_names": YUMI_JOINTS, "initial_positions": START},
    )
    executor = node_procs("executor_node", {"robot_description": str(fixture_urdf)})
    pubs = publish_plan(probe, fixture_trajectory(duration=6.0))

    def status():
        msg = probe.latest("/executor/status")
        return status_values(msg) if msg else {}

    wait_for(
        lambda: (
            status().get("certificate_matched") == "true"
            and int(status().get("joint_state_messages", 0)) > 0
        ),
        60,
        "executor ready",
    )
    answer = probe.call(Trigger, "/execute_grasp")
    assert answer.success, answer.message
    wait_for(lambda: len(probe.received("/yumi/joint_command")) > 100, 30, "streaming")
    mock.kill()  # SIGKILL: the hardware vanishes without a goodbye
    final = wait_for(lambda: status().get("state") == "aborted" and status(), 60, "the abort")
    assert final["reason"].startswith("joint states stale during streaming")
    assert "the hardware stopped answering" in final["reason"]
    assert int(final["points_streamed"]) < int(final["points_total"])
    # it holds: every reference after the abort repeats the last valid one
    streamed = int(final["points_streamed"])
    wait_for(
        lambda: any(
            int(m.header.frame_id) > streamed + 20 for m in probe.received("/yumi/joint_command")
        ),
        30,
        "hold references",
    )
    after = [m for m in probe.received("/yumi/joint_command") if int(m.header.frame_id) >= streamed]
    held = np.array([m.position for m in after])
    assert len(held) > 10 and np.all(held == held[0])
    # a new execution is refused with the reason, and the executor stays up
    refused = probe.call(Trigger, "/execute_grasp")
    # within 1 s of the kill the watchdog's bound (20 ms) is what the refusal names
    assert not refused.success and "no full joint state within " in refused.message
    assert executor.alive()
    del pubs


def test_executor_parameters_are_validated(probe, node_procs, fixture_urdf):
    node_procs("executor_node", {"robot_description": str(fixture_urdf)})
    cases = [
        ({"stream_rate_hz": 5000.0}, "out of range"),
        ({"allowed_start_tolerance": -0.1}, "out of range"),
        ({"joint_state_timeout_s": "soon"}, "Wrong parameter type"),
        ({"robot_description": "/tmp/other.urdf"}, "read-only"),
    ]
    for values, needle in cases:
        (result,) = set_remote_parameters(probe, "certgrasp_executor", values)
        assert not result.successful and needle in result.reason, (values, result.reason)
    (ok,) = set_remote_parameters(probe, "certgrasp_executor", {"stream_rate_hz": 100.0})
    assert ok.successful
    answer = probe.call(Trigger, "/cancel_grasp")
    assert not answer.success and answer.message == "nothing to cancel (state idle)"


def run_node(module: str, *params: str) -> subprocess.CompletedProcess:
    args = [sys.executable, "-m", f"certgrasp_ros.nodes.{module}", "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.run(args, capture_output=True, text=True, cwd=REPO, timeout=60)


def test_missing_or_corrupted_bag_is_one_clear_line(tmp_path):
    missing = run_node("mock_hardware_node", "mode:=playback", f"bag:={tmp_path / 'none'}")
    assert missing.returncode == 2
    assert missing.stderr.strip() == (
        f"certgrasp_mock_hardware: error: bag {tmp_path / 'none'} does not exist"
    )
    broken = tmp_path / "broken"
    broken.mkdir()
    for f in BAG.iterdir():
        data = f.read_bytes()
        (broken / f.name.replace(BAG.name, "broken")).write_bytes(
            data[: len(data) // 3]
            if f.suffix == ".mcap"
            else data.replace(BAG.name.encode(), b"broken")
        )
    corrupted = run_node("mock_hardware_node", "mode:=playback", f"bag:={broken}")
    assert corrupted.returncode == 2
    line = corrupted.stderr.strip()
    assert line.startswith(f"certgrasp_mock_hardware: error: bag {broken} ")
    assert "corrupted" in line or "cannot be opened" in line
    assert len(line.splitlines()) == 1
    no_bag = run_node("mock_hardware_node", "mode:=playback")
    assert no_bag.returncode == 2 and "needs the parameter bag" in no_bag.stderr
    bad_mode = run_node("mock_hardware_node", "mode:=simulate")
    assert bad_mode.returncode == 2 and "mode must be mirror, twin or playback" in bad_mode.stderr

    demo = subprocess.run(
        [
            sys.executable,
            "-m",
            "certgrasp_ros.cli.main",
            "demo",
            "--bag",
            str(tmp_path / "none"),
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert demo.returncode == 2
    assert demo.stderr.strip() == f"certgrasp demo: error: bag {tmp_path / 'none'} does not exist"
    for args, message in (
        (["--q0", "1,2"], "--q0 '1,2': expected six numbers x1,x2,y1,y2,th1,th2"),
        (
            ["--theta", "5"],
            "--q0 θ range [-6, 6]° must lie within the certified range ±5° (--theta)",
        ),
    ):
        bad = subprocess.run(
            [sys.executable, "-m", "certgrasp_ros.cli.main", "demo", *args, "--out", str(tmp_path)],
            capture_output=True,
            text=True,
            cwd=REPO,
            timeout=60,
        )
        assert bad.returncode == 2 and bad.stderr.strip() == f"certgrasp demo: error: {message}"


def test_limit_violation_and_malformed_trajectories(probe, node_procs, fixture_urdf):
    """A reference beyond a joint limit stops the stream (holding) with the reason; a
    malformed trajectory message is rejected on arrival and execution refused with why."""
    from diagnostic_msgs.msg import DiagnosticArray as Diag
    from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg
    from trajectory_msgs.msg import JointTrajectoryPoint

    from certgrasp_ros.nodes.node_support import LATCHED_QOS
    from certgrasp_ros.ros_messages import certificate_msg, duration_msg

    probe.subscribe(Diag, "/executor/status", 100)
    probe.subscribe(JointState, "/yumi/joint_command", 5000)
    node_procs(
        "mock_hardware_node",
        {"mode": "mirror", "joint_names": YUMI_JOINTS, "initial_positions": START},
    )
    node_procs("executor_node", {"robot_description": str(fixture_urdf)})

    def status():
        msg = probe.latest("/executor/status")
        return status_values(msg) if msg else {}

    wait_for(lambda: int(status().get("joint_state_messages", 0)) > 0, 60, "executor ready")
    traj_pub = probe.node.create_publisher(
        JointTrajectoryMsg, "/certified_grasp/joint_trajectory", LATCHED_QOS
    )
    cert_pub = probe.node.create_publisher(Diag, "/certified_grasp/certificate", LATCHED_QOS)

    def send(names, times, positions):
        stamp = probe.node.get_clock().now().to_msg()
        msg = JointTrajectoryMsg(joint_names=names)
        msg.header.stamp = stamp
        msg.points = [
            JointTrajectoryPoint(positions=q, time_from_start=duration_msg(t))
            for t, q in zip(times, positions, strict=True)
        ]
        if len(set(names)) == len(names):  # a certificate naming it (malformed: none can)
            points = [
                {"positions": q, "time_from_start": t}
                for t, q in zip(times, positions, strict=True)
            ]
            cert = certificate_naming({"joint_names": names, "points": points})
        else:
            cert = {"certified": True}
        cert_pub.publish(certificate_msg({"certificate": cert}, stamp))
        traj_pub.publish(msg)

    twice = [YUMI_JOINTS[0]] + YUMI_JOINTS[:-1]
    send(twice, [0.0, 1.0], [START, START])
    refused = wait_for(
        lambda: (a := probe.call(Trigger, "/execute_grasp")) and "rejected" in a.message and a,
        30,
        "the rejection",
    )
    assert not refused.success
    assert refused.message == (
        f"the latest trajectory was rejected: joint '{YUMI_JOINTS[0]}' "
        "appears twice in the trajectory"
    )

    # yumi_joint_2_r (upper limit 0.759 rad) is asked to go to 1.0 rad half-way
    over = list(START)
    over[1] = 1.0
    send(YUMI_JOINTS, [0.0, 2.0, 4.0], [START, over, START])
    wait_for(lambda: probe.call(Trigger, "/execute_grasp").success, 30, "execution to start")
    final = wait_for(lambda: (s := status()).get("state") == "aborted" and s, 60, "the abort")
    assert "reference for joint 'yumi_joint_2_r'" in final["reason"]
    assert "above its upper limit 0.7592" in final["reason"]
    commands = [m for m in probe.received("/yumi/joint_command")]
    assert max(m.position[1] for m in commands) <= 0.759218224618
