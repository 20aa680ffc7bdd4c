"""rosbag replay: the shipped recording of a mirror run drives the mock hardware (playback)
and the executor; assertions on what the nodes publish. Also the main job end to end."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO, certificate_naming, wait_for
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from certgrasp_ros.bags import read_messages
from certgrasp_ros.bags.player import BagPlayer
from certgrasp_ros.nodes.node_support import LATCHED_QOS
from certgrasp_ros.ros_messages import certificate_msg, status_values, to_seconds

pytestmark = pytest.mark.ros

BAG = REPO / "test" / "data" / "bags" / "fixture_square_joint_states"
PLAN_TOPICS = ["/certified_grasp/joint_trajectory", "/certified_grasp/certificate"]


def recorded_states() -> tuple[list[str], np.ndarray]:
    msgs = read_messages(BAG, ["/joint_states"])
    names = list(msgs[0][2].name)
    return names, np.array([m.position for _, _, m in msgs])


def test_recording_drives_mock_hardware_and_executor(probe, node_procs, fixture_urdf):
    probe.subscribe(JointState, "/joint_states", 5000)
    probe.subscribe(DiagnosticArray, "/executor/status", 50)
    probe.subscribe(DiagnosticArray, "/mock_hardware/divergence", 50)
    node_procs("mock_hardware_node", {"mode": "playback", "bag": str(BAG)})
    node_procs("executor_node", {"robot_description": str(fixture_urdf)})
    player = BagPlayer(probe.node, BAG, topics=PLAN_TOPICS[:1])  # the recorded trajectory
    player.play()
    # its recorded certificate predates trajectory digests, which the executor requires:
    # a certificate naming the recorded trajectory, with its stamp (certified as recorded)
    recorded = read_messages(BAG, PLAN_TOPICS[:1])[0][2]
    certificate = certificate_naming(
        {
            "joint_names": list(recorded.joint_names),
            "points": [
                {"positions": list(p.positions), "time_from_start": to_seconds(p.time_from_start)}
                for p in recorded.points
            ],
        }
    )
    cert_pub = probe.node.create_publisher(DiagnosticArray, PLAN_TOPICS[1], LATCHED_QOS)
    cert_pub.publish(certificate_msg({"certificate": certificate}, recorded.header.stamp))

    def executor():
        msg = probe.latest("/executor/status")
        return status_values(msg) if msg else {}

    wait_for(
        lambda: (
            executor().get("certificate_matched") == "true"
            and int(executor().get("joint_state_messages", 0)) > 0
        ),
        60,
        "executor ready",
    )
    waiting = status_values(
        wait_for(lambda: probe.latest("/mock_hardware/divergence"), 30, "divergence report")
    )
    assert waiting["started"] == "false" and waiting["aligned_to"] == "first command"
    answer = probe.call(Trigger, "/execute_grasp")
    assert answer.success, answer.message
    wait_for(lambda: executor().get("state") == "succeeded", 60, "the stream to finish")
    final = executor()
    assert final["points_streamed"] == final["points_total"] == "501"
    # the recording was made from this very trajectory: playback follows it (the bound is
    # loose: the error includes message latency, which a loaded CI machine stretches)
    assert float(final["max_tracking_error_rad"]) < 0.1
    divergence = wait_for(
        lambda: (
            (d := status_values(probe.latest("/mock_hardware/divergence")))
            and int(d["commands"]) >= 501
            and d
        ),
        30,
        "divergence after the stream",
    )
    assert float(divergence["max_divergence_rad"]) < 0.1
    assert divergence["unknown_joints"] == "[]"

    # every state the mock published is a recorded state (playback, not mirroring)
    names, recorded = recorded_states()
    published = [m for m in probe.received("/joint_states")]
    assert published and all(list(m.name) == names for m in published)
    got = np.array([m.position for m in published])
    nearest = np.min(np.abs(got[:, None, :] - recorded[None, :, :]).max(axis=2), axis=1)
    assert np.all(nearest < 1e-12)
    assert len({tuple(row) for row in got}) > 100  # and it moved through the recording


def test_main_job_runs_on_the_recording(tmp_path):
    """`certgrasp demo` as the README runs it: live planning of the default (square, YuMi
    constraints), the camera step (apriltag_pose on the shipped frame of the tagged square,
    test/data/bags/camera_square, placed inside the plan's Q0), executed on the playback of
    its shipped recording, recorded to a bag. If the planner or robot layer changes the plan,
    the demo says so ('note:'): re-record the bag."""
    bag = tmp_path / "run_bag"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "certgrasp_ros.cli.main",
            "demo",
            "--out",
            str(tmp_path),
            "--record-to",
            str(bag),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=240,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "mock hardware: playback of" in run.stdout and "default_plan_joint_states" in run.stdout
    assert "/plan_grasp:    OK - certified grasp of square: solve " in run.stdout
    assert "note:" not in run.stdout, "the shipped recording no longer matches the default plan"
    # the camera step comes between planning and execution (truth: x 2 mm, y -1 mm, θ 2°)
    out = run.stdout
    assert "apriltag_pose:  IN Q0 - The object is inside Q0" in out
    # the placement check uses the box the demo plan was asked to certify (--q0)
    assert "Q0: x -3.0…+3.0 mm, y -3.0…+3.0 mm, θ -6.0…+6.0°" in out
    assert "holding the requested box x [-3, 3] mm, y [-3, 3] mm, θ [-6, 6]°" in out
    assert out.index("/plan_grasp:") < out.index("apriltag_pose:") < out.index("/execute_grasp:")
    placed = re.search(r"object: +square at x (\S+) m, y (\S+) m, theta (\S+) deg", out)
    assert placed, out
    x, y, theta = (float(v) for v in placed.groups())
    assert abs(x - 0.002) < 5e-4 and abs(y + 0.001) < 5e-4 and abs(theta - 2.0) < 0.5
    assert "execution:      succeeded" in run.stdout
    total = int(run.stdout.split("streaming ")[1].split(" points")[0])
    assert f"streamed:       {total}/{total} points" in run.stdout
    assert f"bag:            {bag}" in run.stdout
    counts: dict[str, int] = {}
    for topic, _, _ in read_messages(bag):
        counts[topic] = counts.get(topic, 0) + 1
    assert counts["/yumi/joint_command"] >= total and counts["/joint_states"] > 0
    assert counts["/certified_grasp/joint_trajectory"] == 1
    assert counts["/mock_hardware/divergence"] >= 1
    assert counts["/object_in_q0"] >= 1 and counts["/object_placement"] >= 1


def test_main_job_does_not_execute_when_the_camera_misses_the_object(tmp_path):
    """The camera step gates execution: fed the frame of the T (no square tag in view), the
    demo plans the certified square grasp but never calls /execute_grasp, and exits 1."""
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "certgrasp_ros.cli.main",
            "demo",
            "--camera-bag",
            str(REPO / "test" / "data" / "bags" / "camera_poses"),
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=240,
    )
    assert run.returncode == 1, run.stdout + run.stderr
    assert "/plan_grasp:    OK - certified grasp of square" in run.stdout
    assert "apriltag_pose:  NOT IN Q0" in run.stdout
    assert "/execute_grasp" not in run.stdout
    assert "not in the certified Q0" in run.stderr


def test_main_job_refuses_a_plan_whose_trajectory_is_not_its_own(tmp_path):
    """A certified T plan (the verifier's test plan) with a synthetic joint trajectory that
    has nothing to do with its finger paths: the planner node re-verifies the trajectory,
    refuses the plan and the demo never executes (issue 19 item 1; the T's fingers are too
    far apart for YuMi's grippers, so no trajectory of this plan could be certified)."""
    import json

    from conftest import fixture_trajectory

    plan = json.loads((REPO / "test" / "data" / "plans" / "t_grasp.json").read_text())
    plan["joint_trajectory"] = fixture_trajectory(duration=1.0)
    plan["grasp_frame"] = {"xyz": [0.4, 0.0, 0.003], "rpy": [0.0, 0.0, 0.0]}
    plan["robot"] = "yumi"
    path = tmp_path / "t_plan.json"
    path.write_text(json.dumps(plan))
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "certgrasp_ros.cli.main",
            "demo",
            "--plan-file",
            str(path),
            "--camera",
            "bag",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=240,
    )
    assert run.returncode == 1, run.stdout + run.stderr
    assert "/execute_grasp" not in run.stdout
    assert "the joint trajectory does not follow the certified finger paths" in (
        run.stdout + run.stderr
    )
