"""The closing summary of `certgrasp demo`: what was certified, executed, streamed, recorded.

Plain data in, lines on stdout out (no ROS): the demo's client gathers the executor's and
the mock hardware's status key/values and the sequence numbers and stamps of the commands
it received; this module turns them into the lines a user reads after a run.
"""

from __future__ import annotations

from pathlib import Path

PERIOD_MS = 4.0  # the executor's command period (250 Hz): jitter is measured against it


def stream_report(total: int, commands: list[tuple[int, float]]) -> tuple[int, int, int, str]:
    """(commands received, points missing, sequence gaps, rate text) of the commands of one
    stream of `total` points, given as (seq, stamp s) in arrival order; sequence numbers
    outside 0..total-1 (no frame id, or a held reference) are not part of the stream."""
    import numpy as np

    stream = [(s, t) for s, t in commands if 0 <= s < total]
    seqs = np.array([s for s, _ in stream])
    stamps = np.array([t for _, t in stream])
    gaps = int(np.sum(np.diff(seqs) != 1)) if len(seqs) > 1 else 0
    missing = total - len(set(seqs.tolist()))
    if len(stamps) > 1:
        periods = np.diff(stamps) * 1e3
        rate = (
            f"{1e3 / periods.mean():.1f} Hz (mean period {periods.mean():.3f} ms, p99 "
            f"|period - {PERIOD_MS:g} ms| {np.percentile(np.abs(periods - PERIOD_MS), 99):.2f} ms)"
        )
    else:
        rate = "n/a"
    return len(seqs), missing, gaps, rate


def print_summary(
    plan_message: str,
    status: dict,
    divergence: dict | None,
    commands: list[tuple[int, float]],
    bag: Path,
    counts: dict[str, int],
    placement: dict | None = None,
) -> None:
    """Print the summary of a run whose grasp was certified and executed. `status`: the
    executor's last status key/values; `divergence`: the mock hardware's (playback only);
    `counts`: messages per recorded topic; `placement`: apriltag_pose's verdict (camera
    step only)."""
    total, streamed = int(status["points_total"]), int(status["points_streamed"])
    received, missing, gaps, rate = stream_report(total, commands)
    print(f"  certified:      yes - {plan_message}")
    if placement and "x" in placement:
        print(
            f"  object:         {placement.get('object', '?')} at x {float(placement['x']):+.4f}"
            f" m, y {float(placement['y']):+.4f} m, theta {float(placement['theta_deg']):+.1f}"
            " deg (grasp frame): inside Q0"
        )
    print(
        f"  execution:      {status['state']}"
        + (f" ({status['reason']})" if status.get("reason") else "")
    )
    print(
        f"  streamed:       {streamed}/{total} points at {rate}; received here: {received} "
        f"({missing} missing, {gaps} sequence gaps)"
    )
    print(
        f"  tracking error: max {float(status['max_tracking_error_rad']):.4f} rad "
        "(|/joint_states - latest reference|)"
    )
    if divergence:
        print(
            f"  divergence:     max {float(divergence['max_divergence_rad']):.4f} rad, rms "
            f"{float(divergence['rms_divergence_rad']):.4f} rad between the commands and the "
            "recording"
        )
    print(f"  bag:            {bag} ({sum(counts.values())} messages)")
