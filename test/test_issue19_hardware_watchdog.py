"""Issue 19 item 2: hardware faults stop the stream (plain tests of the streamer, no ROS).

A watchdog in stream cycles (no new state for 5 periods of 250 Hz = 20 ms aborts), an
abort when the state freezes while the reference moves, and `succeeded` only when the
final state is at the goal and stopped (joint_trajectory_controller's goal tolerances,
`goal_time`, `stopped_velocity_tolerance`)."""

from __future__ import annotations

import numpy as np
from conftest import START, fixture_trajectory, fixture_urdf_text

from certgrasp_ros.execution import (
    StreamSettings,
    StreamState,
    TrajectoryStreamer,
    limits_from_urdf,
    trajectory_from_plan,
)

RATE = 250.0
DT = 1.0 / RATE


def streamer(tmp_path, duration: float = 1.0, dwell: float = 0.0, **settings) -> TrajectoryStreamer:
    """A streamer of the fixture motion (after `dwell` s at its start), started at t = 0."""
    urdf = tmp_path / "yumi.urdf"
    urdf.write_text(fixture_urdf_text())
    limits = limits_from_urdf(urdf)
    jt = fixture_trajectory(duration=duration)
    if dwell:
        for p in jt["points"]:
            p["time_from_start"] += dwell
        jt["points"].insert(0, {"positions": list(START), "time_from_start": 0.0})
    traj = trajectory_from_plan({"joint_trajectory": jt}, limits.names())
    s = TrajectoryStreamer(traj, limits, StreamSettings(rate_hz=RATE, **settings))
    s.start(0.0)
    return s


def run(s: TrajectoryStreamer, ticks: int, hardware) -> list:
    """Tick the streamer; `hardware(k, last_reference)` gives (state age s, measured)."""
    refs = []
    last = s.trajectory.start
    for k in range(ticks):
        age, measured = hardware(k, last)
        ref = s.step(k * DT, age, measured)
        refs.append(ref)
        if ref is not None:
            last = ref.positions
        if not s.state.active:
            break
    return refs


def mirror(k, last):
    return 0.001, last


def test_issue19_item2_killed_hardware_aborts_after_five_missed_cycles(tmp_path):
    """The reproduction: states stop 20 ms into a 1 s stream (kill -9 of the mock)."""
    s = streamer(tmp_path)
    frozen_at = {}

    def killed(k, last):
        if k < 5:
            return 0.001, last
        frozen_at.setdefault("q", last)
        return (k - 4) * DT, frozen_at["q"]  # no new message since tick 4

    run(s, 2 * s.total, killed)
    assert s.state is StreamState.ABORTED
    assert s.reason.startswith("joint states stale during streaming (24 ms old, 6.0 cycles;")
    assert "watchdog 5 cycles = 20 ms at 250 Hz): the hardware stopped answering" in s.reason
    assert s.streamed == 10  # 20 ms of states missed, not the whole trajectory
    assert s.settings.state_timeout_s == 0.02


def test_issue19_item2_watchdog_is_in_cycles_and_parameterised(tmp_path):
    late = streamer(tmp_path)
    run(late, 50, lambda k, last: (4.9 * DT, last))  # always just under five periods
    assert late.state is StreamState.STREAMING
    patient = streamer(tmp_path, state_timeout_cycles=50)
    run(patient, 100, lambda k, last: (40 * DT, last))
    assert patient.state is StreamState.STREAMING
    run(patient, 1, lambda k, last: (51 * DT, last))
    assert patient.state is StreamState.ABORTED and "watchdog 50 cycles = 200 ms" in patient.reason


def test_issue19_item2_a_frozen_state_while_the_command_moves_aborts(tmp_path):
    """States keep coming but never change (disable_commands, a dead driver repeating its
    last reading): abort once the reference has moved on for stalled_cycles periods."""
    s = streamer(tmp_path)
    start = s.trajectory.start.copy()
    run(s, s.total, lambda k, last: (0.001, start))
    assert s.state is StreamState.ABORTED
    assert s.reason.startswith(
        "joint states stopped changing while the command moves: the state has not changed for "
    )
    assert "ms), 25 of them with the reference of joint " in s.reason
    assert "more than 0.002 away" in s.reason and "the hardware is not following" in s.reason
    assert s.streamed < s.total // 2


def test_issue19_item2_a_robot_lagging_after_a_dwell_is_not_frozen(tmp_path):
    """Half a second at the start point, then motion; the state follows 80 ms late."""
    s = streamer(tmp_path, dwell=0.5)
    history = []

    def lagging(k, last):
        history.append(last)
        return 0.001, history[max(0, len(history) - 20)]

    refs = run(s, 2 * s.total, lagging)
    assert s.state is StreamState.SUCCEEDED, s.reason
    assert len(refs) > s.total


def test_issue19_item2_a_lagging_state_is_not_a_frozen_one(tmp_path):
    """A robot 40 ms behind its references keeps changing: it succeeds at the end."""
    s = streamer(tmp_path)
    history = []

    def lagging(k, last):
        history.append(last)
        return 0.001, history[max(0, len(history) - 10)]

    run(s, s.total + 200, lagging)
    assert s.state is StreamState.SUCCEEDED, s.reason


def test_issue19_item2_success_only_at_the_goal_and_stopped(tmp_path):
    # a state that stops 0.21 rad short of the end: goal tolerance violated after goal_time
    short = streamer(tmp_path)
    offset = np.zeros(len(START))
    offset[1] = 0.21
    run(short, short.total + 200, lambda k, last: (0.001, last - offset))
    assert short.state is StreamState.ABORTED and short.streamed == short.total
    assert short.reason == (
        "goal tolerance violated 0.50 s after the last point (goal_time 0.5 s): joint "
        "'yumi_joint_2_r' is 0.2100 from the goal (goal_tolerance 0.01)"
    )
    # within the goal tolerance but still creeping (a sawtooth at 0.05 rad/s, |offset| < 9 mrad)
    wobbly = streamer(tmp_path)
    wobble = np.zeros(len(START))

    def creeping(k, last):
        wobble[0] = 0.009 - 0.0002 * (k % 90)
        return 0.001, last + wobble

    run(wobbly, wobbly.total + 200, creeping)
    assert wobbly.state is StreamState.ABORTED
    assert "joint 'yumi_joint_1_r' still moves at" in wobbly.reason
    assert "(stopped_velocity_tolerance 0.01)" in wobbly.reason
    # goal_time 0: no goal-time limit, duration monitoring ends the wait with the reason
    patient = streamer(tmp_path, goal_time_s=0.0)
    run(patient, 2 * patient.total, lambda k, last: (0.001, last - offset))
    assert patient.state is StreamState.ABORTED
    assert patient.reason.startswith("execution took 1.60 s, longer than the allowed 1.60 s")
    assert patient.reason.endswith(
        "the goal was not reached: joint 'yumi_joint_2_r' is "
        "0.2100 from the goal (goal_tolerance 0.01)"
    )
    # a mirror reaches the goal: succeeded a few ticks after the last point
    good = streamer(tmp_path)
    refs = run(good, good.total + 50, mirror)
    assert good.state is StreamState.SUCCEEDED and good.streamed == good.total
    assert len(refs) <= good.total + 8
    # both checks off: succeeded at the last point, as before the goal check existed
    blind = streamer(tmp_path, goal_tolerance=0.0, stopped_velocity_tolerance=0.0)
    run(blind, blind.total, lambda k, last: (0.001, None))
    assert blind.state is StreamState.SUCCEEDED


def test_issue19_item2_cancel_while_settling_holds_the_end(tmp_path):
    s = streamer(tmp_path)
    offset = np.full(len(START), 0.05)
    run(s, s.total + 5, lambda k, last: (0.001, last - offset))
    assert s.settling and s.state is StreamState.STREAMING
    s.cancel()
    ref = s.step(10.0, 0.001, s.trajectory.end)
    assert s.state is StreamState.CANCELLED and np.allclose(ref.positions, s.trajectory.end)
