"""Mock hardware core without ROS: mirroring rules and bag playback alignment/divergence;
plus the message converters the nodes use."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import REPO, SQUARE_A, fixture_plan

from certgrasp_ros.bags import BagError, read_messages
from certgrasp_ros.execution import trajectory_from_plan
from certgrasp_ros.mock_hardware import MirrorHardware, PlaybackHardware, Recording
from certgrasp_ros.ros_messages import (
    certificate_is_certified,
    certificate_msg,
    joint_trajectory_msg,
    markers_msg,
    status_values,
    time_msg,
    trajectory_from_msg,
)

BAG = REPO / "test" / "data" / "bags" / "fixture_square_joint_states"


def test_mirror_follows_commands_ignores_nan_and_can_be_disabled():
    hw = MirrorHardware(["a", "b"], {"a": 0.1}, offset=0.0)
    assert hw.state() == (["a"], [0.1], [0.0])  # b unknown until seeded or commanded
    hw.seed(["a", "b"], [9.0, 0.2])  # seeding never overwrites a known joint
    assert hw.state()[1] == [0.1, 0.2]
    hw.command(["a", "b"], [0.2, math.nan], now=1.0)
    hw.command(["a", "b"], [0.3, 0.25], now=1.1)
    names, pos, vel = hw.state()
    assert pos == pytest.approx([0.3, 0.25]) and vel == pytest.approx([1.0, 0.5])
    hw.disable_commands = True
    hw.command(["a"], [5.0], now=1.2)
    assert hw.state()[1] == pytest.approx([0.3, 0.25])
    shifted = MirrorHardware(["a"], {"a": 0.0}, offset=0.01)
    shifted.command(["a"], [0.5], now=0.0)
    assert shifted.state()[1] == pytest.approx([0.51])


def test_playback_is_aligned_to_the_first_command_and_reports_divergence():
    rec = Recording.from_bag(BAG)
    assert rec.aligned_to == "first command" and rec.times[0] < 0.0 < rec.duration
    hw = PlaybackHardware(rec)
    names, before, _ = hw.state(now=100.0)  # no command yet: the state at the stream start
    assert np.allclose(before, rec.positions[rec.index_at(0.0)])
    commands = read_messages(BAG, ["/yumi/joint_command"])
    stamp = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, _, m in commands]
    for (_, _, m), t in zip(commands, stamp, strict=True):  # the recorded run, replayed
        hw.command(list(m.name), list(m.position), now=50.0 + t - stamp[0])
    report = hw.divergence()
    assert report["started"] and report["commands"] == len(commands)
    assert report["max_divergence_rad"] < 0.01  # a mirror lags its command by about a tick
    _, after, _ = hw.state(now=50.0 + rec.duration + 5.0)
    assert np.allclose(after, rec.positions[-1])  # the recording ended: hold the last state

    other = PlaybackHardware(rec)
    other.command(names, list(np.asarray(before) + 0.2), now=0.0)
    assert other.divergence()["max_divergence_rad"] == pytest.approx(0.2)
    other.command(["not_a_joint"], [0.0], now=0.1)
    assert other.divergence()["unknown_joints"] == ["not_a_joint"]


def test_playback_needs_joint_states(tmp_path):
    with pytest.raises(BagError, match="has no topic /no_states"):
        Recording.from_bag(BAG, state_topic="/no_states")


def test_messages_round_trip_and_carry_the_certificate():
    plan = fixture_plan(True)
    plan["certificate"] = {
        "certified": True,
        "reasons": [],
        "q0": {
            "theta_range_deg": [-9.0, 9.0],
            "inner_box": {"x": [-0.001, 0.001], "y": [-0.002, 0.002], "theta_deg": [-3.0, 3.0]},
        },
        "form_closure_margin": np.float64(0.25),
    }
    stamp = time_msg(1_700_000_000_123_456_789)
    traj = trajectory_from_plan(plan)
    back = trajectory_from_msg(joint_trajectory_msg(traj, stamp))
    assert back.joint_names == traj.joint_names
    assert np.allclose(back.times, traj.times) and np.allclose(back.positions, traj.positions)
    cert = certificate_msg(plan, stamp)
    values = status_values(cert)
    assert certificate_is_certified(cert) and cert.header.stamp == stamp
    assert values["certificate.q0.theta_range_deg"] == "[-9.0, 9.0]"
    assert values["certificate.form_closure_margin"] == "0.25"
    assert values["solver.solver"] == "fixture" and values["object"] == "square"
    plan["certificate"]["certified"] = False
    assert not certificate_is_certified(certificate_msg(plan, stamp))
    markers = markers_msg(plan, stamp)
    spaces = [m.ns for m in markers.markers[1:]]
    assert spaces == [
        "object",
        "finger_paths",
        "finger_paths",
        "finger_paths",
        "finger_paths",
        "q0",
    ]
    first = markers.markers[1]  # object outline, closed, lifted into the base frame
    assert first.header.frame_id == "yumi_base_link" and len(first.points) == 5
    assert first.points[0].x == pytest.approx(0.4 - SQUARE_A) and first.points[0].z == 0.0


def test_a_recording_of_another_plan_is_detected(tmp_path):
    """Playback serves only the plan it was recorded from; the demo checks it (and the main-job
    test fails if the default plan drifts away from test/data/bags/default_plan_joint_states)."""
    from certgrasp_ros.cli.demo import DEFAULT_BAG, recording_mismatch, squeeze_demo_plan
    from certgrasp_ros.execution import validate_trajectory

    default_bag = REPO / "test" / "data" / "bags" / DEFAULT_BAG
    squeeze = squeeze_demo_plan(tmp_path / "plan.json")
    assert recording_mismatch(squeeze, default_bag).startswith(
        f"the recording {default_bag} starts"
    )
    # the shipped bag is self-consistent: its latched plan is the one its states follow
    msg = read_messages(default_bag, ["/certified_grasp/joint_trajectory"])[0][2]
    recorded = validate_trajectory(
        list(msg.joint_names),
        [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points],
        [list(p.positions) for p in msg.points],
    )
    assert recording_mismatch(recorded, default_bag) == ""


def test_detected_pose_goes_into_the_grasp_frame():
    from certgrasp_ros.errors import InputError
    from certgrasp_ros.plan_request import planar_pose_in_grasp_frame

    yaw = 0.3
    q = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    # grasp frame 0.4 m ahead of the base, turned by 0.1 rad about z
    x, y, th = planar_pose_in_grasp_frame(
        "yumi_base_link",
        (0.4, 0.05, 0.003),
        q,
        "yumi_base_link",
        (0.4, 0.0, 0.003),
        (0.0, 0.0, 0.1),
    )
    assert (x, y) == pytest.approx((0.05 * math.sin(0.1), 0.05 * math.cos(0.1)))
    assert th == pytest.approx(0.2)
    assert planar_pose_in_grasp_frame(
        "", (0.01, 0.02, 0.0), q, "b", (0, 0, 0), (0, 0, 0)
    ) == pytest.approx((0.01, 0.02, 0.3))
    with pytest.raises(InputError, match="frame 'camera_link'"):
        planar_pose_in_grasp_frame(
            "camera_link", (0, 0, 0), q, "yumi_base_link", (0, 0, 0), (0, 0, 0)
        )
