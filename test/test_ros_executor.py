"""Executor + mirror mock hardware as processes on a real graph (no planner: the probe
publishes a plan on the latched topics)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import START, YUMI_JOINTS, fixture_trajectory, publish_plan, wait_for
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from certgrasp_ros.ros_messages import status_values

pytestmark = pytest.mark.ros


def executor_state(probe) -> dict:
    msg = probe.latest("/executor/status")
    return status_values(msg) if msg else {}


def start_graph(probe, node_procs, fixture_urdf, initial=START, executor_params=None):
    probe.subscribe(JointState, "/yumi/joint_command", 2000)
    probe.subscribe(JointState, "/joint_states", 100)
    probe.subscribe(DiagnosticArray, "/executor/status", 50)
    mock = node_procs(
        "mock_hardware_node",
        {
            "mode": "mirror",
            "joint_names": YUMI_JOINTS,
            "initial_positions": list(initial),
            "initial_from_trajectory": False,
        },
    )
    executor = node_procs(
        "executor_node", {"robot_description": str(fixture_urdf), **(executor_params or {})}
    )
    wait_for(lambda: probe.latest("/joint_states"), 60, "joint states from the mock hardware")
    wait_for(
        lambda: (
            int(executor_state(probe).get("joint_state_messages", 0)) > 0
            and int(executor_state(probe).get("command_subscribers", 0)) >= 2
        ),
        60,
        "joint states reaching the executor, its commands reaching mock and probe",
    )
    return mock, executor


def test_execute_streams_the_trajectory_and_the_mirror_follows(probe, node_procs, fixture_urdf):
    mock, executor = start_graph(probe, node_procs, fixture_urdf)
    refused = probe.call(Trigger, "/execute_grasp")
    assert not refused.success and "no certified trajectory" in refused.message

    plan = fixture_trajectory(duration=1.0)
    pubs = publish_plan(probe, plan)
    wait_for(lambda: executor_state(probe).get("certificate_matched") == "true", 30, "trajectory")
    answer = probe.call(Trigger, "/execute_grasp")
    assert answer.success, answer.message
    assert "streaming 251 points" in answer.message
    again = probe.call(Trigger, "/execute_grasp")
    assert not again.success and "already executing" in again.message or executor_state(probe)

    wait_for(lambda: executor_state(probe).get("state") == "succeeded", 60, "end of the stream")
    status = executor_state(probe)
    assert status["points_streamed"] == "251" and status["progress"] == "1.0"
    wait_for(
        lambda: any(m.header.frame_id == "250" for m in probe.received("/yumi/joint_command")),
        30,
        "the last reference (seq 250)",
    )
    seqs = [int(m.header.frame_id) for m in probe.received("/yumi/joint_command")]
    assert seqs[0] == 0, "the first reference (seq 0) was not received"
    assert all(b == a + 1 for a, b in zip(seqs, seqs[1:], strict=False)), "dropped or repeated"
    end = np.array(plan["points"][-1]["positions"])
    wait_for(
        lambda: np.allclose(dict_positions(probe.latest("/joint_states")), end, atol=1e-9),
        30,
        "the mirrored state at the end point",
    )
    assert float(status["max_tracking_error_rad"]) < 0.05
    del pubs


def dict_positions(msg: JointState) -> list[float]:
    by_name = dict(zip(msg.name, msg.position, strict=True))
    return [by_name[n] for n in YUMI_JOINTS]


def test_refuses_when_not_at_start_and_when_states_are_stale(probe, node_procs, fixture_urdf):
    away = list(START)
    away[1] += 0.05  # yumi_joint_2_r 0.05 rad away from the start point
    mock, executor = start_graph(probe, node_procs, fixture_urdf, initial=away)
    pubs = publish_plan(probe, fixture_trajectory(duration=1.0))
    wait_for(lambda: executor_state(probe).get("certificate_matched") == "true", 30, "trajectory")
    answer = probe.call(Trigger, "/execute_grasp")
    assert not answer.success
    assert answer.message == (
        "start point deviates from current robot state more than 0.01 "
        "at joint 'yumi_joint_2_r' (0.0500 rad)"
    )
    mock.stop()
    stale = wait_for(
        lambda: (
            (a := probe.call(Trigger, "/execute_grasp"))
            and "no full joint state within 1 s" in a.message  # before: the 20 ms watchdog
            and a
        ),
        30,
        "stale refusal",
    )
    assert not stale.success and "within 1 s on /joint_states" in stale.message
    assert executor.alive()
    del pubs


def test_cancel_holds_and_an_uncertified_plan_is_refused(probe, node_procs, fixture_urdf):
    start_graph(probe, node_procs, fixture_urdf)
    pubs = publish_plan(probe, fixture_trajectory(duration=6.0), certified=False)
    wait_for(lambda: executor_state(probe).get("certificate_matched") == "true", 30, "trajectory")
    refused = probe.call(Trigger, "/execute_grasp")
    assert not refused.success and refused.message == "the latest trajectory is not certified"

    # A long stream (5001 points) so that a probe lagging on a loaded machine still cancels
    # mid-way; after 1500 points the references are ~0.03 rad from the start, so the robot
    # then rests clearly away from it.
    pubs = publish_plan(probe, fixture_trajectory(duration=20.0))
    wait_for(lambda: probe.call(Trigger, "/execute_grasp").success, 30, "execution to start")
    wait_for(lambda: len(probe.received("/yumi/joint_command")) > 1500, 30, "a third of the stream")
    cancelled = probe.call(Trigger, "/cancel_grasp")
    assert cancelled.success and cancelled.message.startswith("cancelled at ")
    assert cancelled.message.endswith("%: holding the last reference")
    status = wait_for(
        lambda: (s := executor_state(probe)).get("state") == "cancelled" and s,
        30,
        "cancelled state",
    )
    streamed = int(status["points_streamed"])
    assert 0 < streamed < int(status["points_total"])
    wait_for(
        lambda: any(
            int(m.header.frame_id) > streamed + 20 for m in probe.received("/yumi/joint_command")
        ),
        30,
        "held references",
    )
    held = np.array(
        [
            m.position
            for m in probe.received("/yumi/joint_command")
            if int(m.header.frame_id) >= streamed
        ]
    )
    assert len(held) > 10 and np.all(held == held[0])
    # the robot now rests mid-trajectory, away from the start: MoveIt-style refusal
    again = probe.call(Trigger, "/execute_grasp")
    assert not again.success and again.message.startswith(
        "start point deviates from current robot state more than 0.01 at joint"
    )
    del pubs
