"""The closing lines of `certgrasp demo`, from plain data (no ROS graph)."""

from __future__ import annotations

from pathlib import Path

from certgrasp_ros.cli.demo_summary import print_summary, stream_report


def test_stream_report_counts_missing_points_and_gaps_and_ignores_commands_off_the_stream():
    # seq 2 lost; -1 (no frame id) and 5 (past the last point) are not part of the stream
    commands = [(0, 10.000), (1, 10.004), (-1, 10.006), (3, 10.012), (4, 10.016), (5, 10.020)]
    received, missing, gaps, rate = stream_report(5, commands)
    assert (received, missing, gaps) == (4, 1, 1)
    # periods 4, 8, 4 ms: mean 5.333 ms; |period - 4| is 0, 4, 0, whose p99 interpolates to 3.92
    assert rate == "187.5 Hz (mean period 5.333 ms, p99 |period - 4 ms| 3.92 ms)"


def test_stream_report_has_no_rate_below_two_commands():
    assert stream_report(3, [(0, 1.0)]) == (1, 2, 0, "n/a")
    assert stream_report(3, []) == (0, 3, 0, "n/a")


STATUS = {
    "state": "succeeded",
    "reason": "trajectory finished",
    "points_total": "3",
    "points_streamed": "3",
    "max_tracking_error_rad": "0.01234",
}


def test_summary_lines_with_placement_and_divergence(capsys):
    print_summary(
        "certified grasp of square",
        STATUS,
        {"max_divergence_rad": "0.5", "rms_divergence_rad": "0.25"},
        [(0, 0.0), (1, 0.004), (2, 0.008)],
        Path("/tmp/bag"),
        {"/joint_states": 7, "/yumi/joint_command": 3},
        {"object": "square", "x": "0.002", "y": "-0.001", "theta_deg": "2.0"},
    )
    assert capsys.readouterr().out.splitlines() == [
        "  certified:      yes - certified grasp of square",
        "  object:         square at x +0.0020 m, y -0.0010 m, theta +2.0 deg (grasp frame): "
        "inside Q0",
        "  execution:      succeeded (trajectory finished)",
        "  streamed:       3/3 points at 250.0 Hz (mean period 4.000 ms, p99 |period - 4 ms| "
        "0.00 ms); received here: 3 (0 missing, 0 sequence gaps)",
        "  tracking error: max 0.0123 rad (|/joint_states - latest reference|)",
        "  divergence:     max 0.5000 rad, rms 0.2500 rad between the commands and the recording",
        "  bag:            /tmp/bag (10 messages)",
    ]


def test_summary_leaves_out_what_the_run_did_not_have(capsys):
    """No camera step (placement None), no verdict yet ({}), mirror mode (no divergence)."""
    status = dict(STATUS, reason="")
    for placement in (None, {}):
        print_summary("certified", status, {}, [], Path("b"), {}, placement)
        lines = capsys.readouterr().out.splitlines()
        assert [line.split(":")[0].strip() for line in lines] == [
            "certified",
            "execution",
            "streamed",
            "tracking error",
            "bag",
        ]
        assert lines[1] == "  execution:      succeeded"
        assert "3/3 points at n/a; received here: 0 (3 missing, 0 sequence gaps)" in lines[2]
