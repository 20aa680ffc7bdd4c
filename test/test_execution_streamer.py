"""Execution core without ROS: validation rules, interpolation, limits, staleness, duration
(the hardware watchdog and the goal check: test_issue19_hardware_watchdog.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import START, YUMI_JOINTS, fixture_trajectory, fixture_urdf_text

from certgrasp_ros.execution import (
    JointLimit,
    JointLimits,
    JointStateMonitor,
    StreamSettings,
    StreamState,
    TrajectoryError,
    TrajectoryStreamer,
    limits_from_urdf,
    points_at_rate,
    start_state_problem,
    trajectory_from_plan,
    validate_trajectory,
)

NAMES = ["a", "b"]
LIMITS = JointLimits({"a": JointLimit(-1.0, 1.0, 2.0), "b": JointLimit(-1.0, 1.0, 2.0)})


def two_joint(times, positions):
    return validate_trajectory(NAMES, times, positions, LIMITS.names())


@pytest.mark.parametrize(
    ("names", "times", "positions", "needle"),
    [
        (["a", "a"], [0.0, 1.0], [[0, 0], [1, 1]], "appears twice"),
        (["a", "z"], [0.0, 1.0], [[0, 0], [1, 1]], "'z' is not a joint"),
        (["a", "b"], [0.0, 1.0], [[0, 0], [1]], "point 1 has 1 positions for 2 joints"),
        (
            ["a", "b"],
            [0.0, 1.0, 1.0],
            [[0, 0], [1, 1], [1, 1]],
            "not strictly increasing at point 2",
        ),
        (["a", "b"], [0.5, 0.2], [[0, 0], [1, 1]], "not strictly increasing at point 1"),
        (["a", "b"], [0.0, 1.0], [[0, 0], [math.nan, 1]], "non-finite position for joint 'a'"),
        (["a", "b"], [-0.1, 1.0], [[0, 0], [1, 1]], "negative"),
        ([], [0.0], [[]], "no joint names"),
        (["a", "b"], [], [], "no points"),
    ],
)
def test_validation_rejects_like_joint_trajectory_controller(names, times, positions, needle):
    with pytest.raises(TrajectoryError, match=needle):
        validate_trajectory(names, times, positions, LIMITS.names())


def test_sample_interpolates_linearly_and_clamps():
    traj = two_joint([0.0, 1.0, 3.0], [[0, 0], [1, -1], [0, 1]])
    assert np.allclose(traj.sample(-1.0), [0, 0])
    assert np.allclose(traj.sample(0.25), [0.25, -0.25])
    assert np.allclose(traj.sample(2.0), [0.5, 0.0])
    assert np.allclose(traj.sample(10.0), [0, 1])
    assert points_at_rate(3.0, 250.0) == 751
    assert points_at_rate(0.01, 250.0) == 4  # t = 0, 4, 8 ms and the end point at 10 ms


def mirrored_steps(s: TrajectoryStreamer, n: int, dt: float, t0: float = 0.0) -> list:
    """n ticks of a hardware whose state is the previous reference (a mirror)."""
    refs = []
    state = s.trajectory.start
    for k in range(n):
        refs.append(s.step(t0 + dt * k, 0.0, state))
        if refs[-1] is not None:
            state = refs[-1].positions
    return refs


def test_stream_sends_every_point_once_then_holds_the_end():
    traj = two_joint([0.0, 1.0], [[0, 0], [0.5, -0.5]])
    s = TrajectoryStreamer(traj, LIMITS, StreamSettings(rate_hz=10.0, goal_time_s=1.0))
    s.start(0.0)
    refs = mirrored_steps(s, s.total + 8, 0.1)
    assert [r.seq for r in refs] == list(range(s.total + 8))
    assert s.state is StreamState.SUCCEEDED and s.total == 11 and s.streamed == 11
    assert s.reason == "trajectory finished: the state is at the goal"
    streamed = np.array([r.positions for r in refs[: s.total]])
    assert np.allclose(streamed[:, 0], np.linspace(0, 0.5, 11))
    assert all(np.allclose(r.positions, [0.5, -0.5]) for r in refs[s.total :])


def test_stream_aborts_before_a_reference_beyond_a_position_limit_and_holds():
    traj = two_joint([0.0, 1.0, 2.0], [[0.8, 0], [1.2, 0], [0.8, 0]])
    s = TrajectoryStreamer(traj, LIMITS, StreamSettings(rate_hz=10.0))
    s.start(0.0)
    refs = [s.step(0.1 * k, 0.0) for k in range(30)]
    assert s.state is StreamState.ABORTED
    assert "joint 'a'" in s.reason and "above its upper limit 1.0000" in s.reason
    assert max(r.positions[0] for r in refs) <= 1.0
    assert np.allclose(refs[-1].positions, s.last_reference)


def test_stream_aborts_on_a_velocity_limit():
    traj = two_joint([0.0, 0.1], [[0, 0], [0, 0.5]])  # 5 rad/s > 2 rad/s
    s = TrajectoryStreamer(traj, LIMITS, StreamSettings(rate_hz=100.0))
    s.start(0.0)
    for k in range(5):
        s.step(0.01 * k, 0.0)
    assert s.state is StreamState.ABORTED
    assert "joint 'b'" in s.reason and "velocity limit 2.000" in s.reason


def test_stream_aborts_when_joint_states_go_stale_and_when_too_slow():
    traj = two_joint([0.0, 1.0], [[0, 0], [0.5, 0]])
    settings = StreamSettings(rate_hz=10.0, state_timeout_cycles=10)
    stale = TrajectoryStreamer(traj, LIMITS, settings)
    stale.start(0.0)
    stale.step(0.0, 0.02)
    stale.step(0.1, 1.5)
    assert stale.state is StreamState.ABORTED and "stale" in stale.reason
    assert "1500 ms old, 15.0 cycles" in stale.reason and stale.streamed == 1

    slow = TrajectoryStreamer(traj, LIMITS, StreamSettings(rate_hz=10.0))
    slow.start(0.0)
    slow.step(0.0, 0.0)
    slow.step(1.7, 0.0)  # a 1.7 s stall: 1.0 s x 1.1 + 0.5 s = 1.6 s allowed
    assert slow.state is StreamState.ABORTED and "longer than the allowed 1.60 s" in slow.reason


def test_cancel_holds_the_last_reference():
    traj = two_joint([0.0, 1.0], [[0, 0], [0.5, 0]])
    s = TrajectoryStreamer(traj, LIMITS, StreamSettings(rate_hz=10.0))
    s.start(0.0)
    for k in range(4):
        s.step(0.1 * k, 0.0)
    s.cancel()
    held = [s.step(0.5 + 0.1 * k, 0.0) for k in range(3)]
    assert s.state is StreamState.CANCELLED and 0.0 < s.progress < 1.0
    assert all(np.allclose(r.positions, [0.15, 0.0]) for r in held)


def test_start_state_check_names_the_worst_joint():
    start = np.array([0.0, 0.0])
    assert start_state_problem(NAMES, start, np.array([0.005, -0.009]), 0.01) is None
    msg = start_state_problem(NAMES, start, np.array([0.005, 0.02]), 0.01)
    assert msg.startswith(
        "start point deviates from current robot state more than 0.01 at joint 'b'"
    )
    assert start_state_problem(NAMES, start, np.array([1.0, 1.0]), 0.0) is None  # 0 disables


def test_joint_state_monitor_needs_every_joint_and_ignores_nan():
    m = JointStateMonitor()
    m.update(["a"], [0.1], now=10.0)
    assert m.age(NAMES, 10.0) == math.inf and m.positions(NAMES) is None
    m.update(["b", "a"], [0.2, math.nan], now=10.5)
    assert m.age(NAMES, 11.0) == pytest.approx(1.0)
    assert np.allclose(m.positions(NAMES), [0.1, 0.2])


def test_limits_from_urdf_and_the_fixture_plan(tmp_path):
    path = tmp_path / "r.urdf"
    path.write_text(fixture_urdf_text())
    limits = limits_from_urdf(path)
    assert limits.names() == YUMI_JOINTS
    lower, upper, velocity = limits.arrays(["yumi_joint_2_r", "gripper_l_joint"])
    assert np.allclose(upper, [0.759218224618, 0.025]) and np.allclose(
        velocity, [3.14159265359, 2.0]
    )
    traj = trajectory_from_plan({"joint_trajectory": fixture_trajectory()}, limits.names())
    assert np.allclose(traj.start, START)
    s = TrajectoryStreamer(traj, limits)
    s.start(0.0)
    mirrored_steps(s, s.total + 8, 1 / 250.0)
    assert s.state is StreamState.SUCCEEDED and s.total == 501


def test_limits_from_bad_urdf(tmp_path):
    with pytest.raises(Exception, match="does not exist"):
        limits_from_urdf(tmp_path / "none.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><joint")
    with pytest.raises(Exception, match="not valid XML"):
        limits_from_urdf(bad)
