"""`certgrasp experiment` on the physics twin, as a user runs it, and the replay of one run.

One inside placement of the square (the demo's YuMi plan, test/data/plans/square_yumi.json)
must end at the goal, one just outside Q0 must be called outside by the camera node and be
refused by the executor. Then the inside run's bag (camera frames, joint states, the latched
plan) is replayed into apriltag_pose, the executor and a playback mock hardware: the same
verdict, and the same command stream to 1e-9.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO, wait_for
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from certgrasp_ros.bags import read_messages
from certgrasp_ros.bags.player import BagPlayer
from certgrasp_ros.ros_messages import status_values

pytestmark = pytest.mark.ros

PLAN = REPO / "test" / "data" / "plans" / "square_yumi.json"
PLAN_TOPICS = ["/certified_grasp/joint_trajectory", "/certified_grasp/certificate"]
CAMERA_TOPICS = ["/camera/camera/color/image_raw", "/camera/camera/color/camera_info"]


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    out = tmp_path_factory.mktemp("twin") / "exp"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "certgrasp_ros.cli.main",
            "experiment",
            "square",
            "--plan-file",
            str(PLAN),
            "--placements",
            "1",
            "--outside",
            "1",
            "--seed",
            "3",
            "-o",
            str(out),
            "--json",
            "--timeout",
            "400",
        ],
        capture_output=True,
        text=True,
        timeout=450,
        cwd=REPO,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return json.loads(run.stdout), out


def test_one_placement_ends_at_the_goal_and_the_outside_one_is_refused(experiment):
    summary, out = experiment
    inside, outside = summary["placements"]
    assert inside["kind"] == "inside" and inside["in_q0"]
    assert inside["camera_verdict"] == "inside" and inside["executed"]
    assert inside["success"] and inside["translation_mm"] <= 2.0 and inside["rotation_deg"] <= 1.0
    assert not outside["in_q0"] and outside["camera_verdict"] == "outside"
    assert not outside["executed"] and "not in the certified Q0" in outside["executor_message"]
    np.testing.assert_allclose(outside["final"], outside["start"], atol=1e-6)  # untouched
    assert summary["success_rate"] == 1.0 and summary["outside_refused"] == 1
    assert (out / "experiment.png").stat().st_size > 10_000
    assert json.loads((out / "summary.json").read_text()) == summary


def test_the_runs_bag_replays_to_the_same_verdict_and_commands(experiment, probe, node_procs):
    summary, _ = experiment
    bag = summary["placements"][0]["bag"]
    live = [m for _, _, m in read_messages(bag, ["/yumi/joint_command"])]
    assert live, "the live run streamed no commands into its bag"
    probe.subscribe(JointState, "/yumi/joint_command", 10000)
    probe.subscribe(DiagnosticArray, "/executor/status", 50)
    probe.subscribe(Bool, "/object_in_q0", 50)
    node_procs("mock_hardware_node", {"mode": "playback", "bag": bag})
    node_procs("executor_node", {"hold_stream": False})
    node_procs("apriltag_pose_node", {"image_qos": "reliable", "object": "square"})
    latched = BagPlayer(probe.node, bag, topics=PLAN_TOPICS)
    latched.play()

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
    camera = BagPlayer(probe.node, bag, topics=CAMERA_TOPICS)
    camera.start(loop=True)
    try:
        verdict = wait_for(lambda: probe.latest("/object_in_q0"), 60, "a camera verdict")
    finally:
        camera.stop()
    assert verdict.data is True  # the live run's verdict: inside
    answer = probe.call(Trigger, "/execute_grasp")
    assert answer.success, answer.message
    wait_for(lambda: executor().get("state") == "succeeded", 60, "the stream to finish")
    total = int(executor()["points_total"])

    def stream(msgs):  # the trajectory's points (the held end point repeats until settled)
        return [m for m in msgs if 0 <= int(m.header.frame_id or -1) < total]

    replayed = wait_for(
        lambda: len(got := stream(probe.received("/yumi/joint_command"))) >= total and got,
        10,
        "every command",
    )
    assert len(stream(live)) == len(replayed) == total
    assert [m.name for m in replayed] == [m.name for m in stream(live)]
    np.testing.assert_allclose(
        [m.position for m in replayed], [m.position for m in stream(live)], rtol=0, atol=1e-9
    )


def test_bad_experiment_input_is_one_line(tmp_path):
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "certgrasp_ros.cli.main",
            "experiment",
            "no_such_object",
            "-o",
            str(tmp_path / "x"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=REPO,
    )
    assert run.returncode == 2
    assert len(run.stderr.strip().splitlines()) == 1 and "Traceback" not in run.stderr
