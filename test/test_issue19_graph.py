"""Issue 19 on a real ROS graph (node processes, private domain from conftest).

Item 1: a forged plan file (its joint trajectory leaves the certified finger paths) is
refused by the planner node; a trajectory its certificate does not name is refused by the
executor before anything is streamed. Item 2: the mock hardware frozen (disable_commands)
or killed (SIGKILL) mid-stream ends `aborted` with the reason, not `succeeded`."""

from __future__ import annotations

import time

import pytest
from conftest import (
    START,
    YUMI_JOINTS,
    fixture_trajectory,
    publish_plan,
    set_remote_parameters,
    wait_for,
)
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from certgrasp_ros.execution import trajectory_digest, trajectory_from_plan
from certgrasp_ros.nodes.node_support import LATCHED_QOS
from certgrasp_ros.ros_messages import status_values, trajectory_from_msg

pytestmark = pytest.mark.ros

MOCK = {
    "mode": "mirror",
    "joint_names": YUMI_JOINTS,
    "initial_positions": START,
    "initial_from_trajectory": False,
}


def status(probe) -> dict:
    msg = probe.latest("/executor/status")
    return status_values(msg) if msg else {}


def wait_ready(probe, what: str, seen: int = 0, holding: dict | None = None) -> None:
    """Until the executor has states, subscribers and a matched plan: `holding` (a fixture
    trajectory) when given, else whatever the latest one is."""
    digest = None
    if holding is not None:
        digest = trajectory_digest(trajectory_from_plan({"joint_trajectory": holding}))
    wait_for(
        lambda: (
            status(probe).get("certificate_matched") == "true"
            and (digest is None or status(probe).get("trajectory_sha256") == digest)
            and int(status(probe).get("joint_state_messages", 0)) > seen
            and int(status(probe).get("command_subscribers", 0)) >= 2
        ),
        60,
        what,
    )


def execute_when_ready(probe, timeout: float):
    """Call /execute_grasp until it accepts (AssertionError with the last refusal)."""
    deadline = time.monotonic() + timeout
    while True:
        answer = probe.call(Trigger, "/execute_grasp")
        if answer.success:
            return answer
        assert time.monotonic() < deadline, f"execution refused: {answer.message}"
        time.sleep(0.05)


def commands(probe) -> int:
    return len(probe.received("/yumi/joint_command"))


def test_issue19_item1_forged_plans_are_refused_by_planner_and_executor(
    probe, node_procs, plan_files, fixture_urdf, tmp_path
):
    probe.subscribe(JointState, "/yumi/joint_command", 5000)
    probe.subscribe(DiagnosticArray, "/executor/status", 100)
    planner = node_procs(
        "planner_node", {"plan_file": str(plan_files["forged"]), "output_dir": str(tmp_path)}
    )
    node_procs("mock_hardware_node", MOCK)
    executor = node_procs("executor_node", {"robot_description": str(fixture_urdf)})

    # the planner re-verifies a loaded plan's trajectory by forward kinematics
    refused = probe.call(Trigger, "/plan_grasp", timeout=120)
    assert not refused.success
    assert refused.message.startswith(
        "plan file not certified by the verifier: the joint trajectory does not follow the "
        "certified finger paths: trajectory at t = 0.004 s: "
    ), refused.message
    assert "mm off the path" in refused.message
    # the genuine plan is published, its certificate naming the published trajectory
    assert set_remote_parameters(
        probe, "certgrasp_planner", {"plan_file": str(plan_files["certified"])}
    )[0].successful
    loaded = probe.call(Trigger, "/plan_grasp", timeout=120)
    assert loaded.success, loaded.message
    probe.subscribe(JointTrajectoryMsg, "/certified_grasp/joint_trajectory", LATCHED_QOS)
    probe.subscribe(DiagnosticArray, "/certified_grasp/certificate", LATCHED_QOS)
    traj = wait_for(lambda: probe.latest("/certified_grasp/joint_trajectory"), 30, "trajectory")
    cert = status_values(
        wait_for(lambda: probe.latest("/certified_grasp/certificate"), 30, "certificate")
    )
    assert cert["certificate.trajectory_matches_fingers"] == "true"
    assert cert["certificate.trajectory.sha256"] == trajectory_digest(trajectory_from_msg(traj))
    planner.stop()

    # the executor: a certified certificate with the same stamp, naming another trajectory
    genuine, other = fixture_trajectory(duration=1.0), fixture_trajectory(duration=1.0)
    other["points"][5]["positions"][0] += 0.3
    pubs = publish_plan(probe, other, named=genuine)
    wait_ready(probe, "executor ready", holding=other)
    answer = probe.call(Trigger, "/execute_grasp")
    assert not answer.success
    assert answer.message.startswith("the trajectory is not the one certified: its sha256 ")
    time.sleep(0.3)
    assert commands(probe) == 0 and status(probe)["state"] == "idle"
    # the genuine pair streams to the end and succeeds at the goal
    pubs = publish_plan(probe, genuine)
    wait_ready(probe, "the genuine plan", holding=genuine)
    answer = probe.call(Trigger, "/execute_grasp")
    assert answer.success, answer.message
    final = wait_for(
        lambda: (s := status(probe)).get("state") not in ("streaming", "idle") and s,
        60,
        "the end of the stream",
    )
    assert final["state"] == "succeeded", final["reason"]
    assert final["reason"] == "trajectory finished: the state is at the goal"
    assert executor.alive()
    del pubs


def test_issue19_item2_frozen_or_killed_hardware_aborts_mid_stream(probe, node_procs, fixture_urdf):
    probe.subscribe(JointState, "/yumi/joint_command", 5000)
    probe.subscribe(DiagnosticArray, "/executor/status", 100)
    mock = node_procs("mock_hardware_node", MOCK)
    # the test watchdog (50 cycles, conftest) while it freezes: the parameter call to the mock
    # can hold up its states for 20 ms on a loaded machine; the default 5 cycles for the kill
    executor = node_procs(
        "executor_node", {"robot_description": str(fixture_urdf), "state_timeout_cycles": 50}
    )
    # long enough that the parameter call (a new service client: DDS discovery) lands mid-way
    pubs = publish_plan(probe, fixture_trajectory(duration=8.0))
    wait_ready(probe, "executor ready")

    # frozen: the mock keeps publishing but stops following (disable_commands)
    answer = probe.call(Trigger, "/execute_grasp")
    assert answer.success, answer.message
    wait_for(lambda: commands(probe) > 25, 30, "streaming")
    assert set_remote_parameters(probe, "certgrasp_mock_hardware", {"disable_commands": True})[
        0
    ].successful
    frozen = wait_for(lambda: (s := status(probe)).get("state") != "streaming" and s, 30, "end")
    assert frozen["state"] == "aborted", frozen
    assert frozen["reason"].startswith(
        "joint states stopped changing while the command moves: the state has not changed for "
    ), frozen["reason"]
    assert "ms), 25 of them with the reference of joint " in frozen["reason"]
    assert frozen["reason"].endswith("the hardware is not following")
    assert int(frozen["points_streamed"]) < int(frozen["points_total"])

    # killed: a fresh mock at the start, SIGKILLed about 20 ms into a 1 s stream
    mock.kill()
    assert set_remote_parameters(probe, "certgrasp_executor", {"state_timeout_cycles": 5})[
        0
    ].successful
    stale = wait_for(
        lambda: (
            (a := probe.call(Trigger, "/execute_grasp"))
            and "no full joint state" in a.message
            and a
        ),
        30,
        "the refusal without hardware",
    )
    assert stale.message.startswith("no full joint state within 20 ms on /joint_states (last ")
    fresh = node_procs("mock_hardware_node", MOCK)  # it mirrors the held reference at once
    held = list(probe.latest("/yumi/joint_command").position)
    pubs = publish_plan(probe, fixture_trajectory(duration=1.0, start=held))
    # refused (start point, stale states) until the new mock's states at START arrive
    execute_when_ready(probe, 60.0)
    before = commands(probe)
    wait_for(lambda: commands(probe) >= before + 5, 30, "streaming")
    fresh.kill()  # SIGKILL: the hardware vanishes without a goodbye
    final = wait_for(lambda: (s := status(probe)).get("state") != "streaming" and s, 30, "end")
    assert final["state"] == "aborted", final
    assert final["reason"].startswith("joint states stale during streaming ("), final["reason"]
    assert (
        "watchdog 5 cycles = 20 ms at 250 Hz): the hardware stopped answering" in (final["reason"])
    )
    assert int(final["points_streamed"]) < int(final["points_total"])
    assert executor.alive()
    del pubs
