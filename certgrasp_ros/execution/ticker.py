"""A fixed-rate loop driven by absolute deadlines on the monotonic clock.

A ROS timer (or `sleep(period)` after the work) drifts: each period adds the callback's run
time and the wake-up latency. Here tick k is due at t0 + k * period, computed from the start,
so errors never accumulate; a late tick runs immediately and the schedule stays put.
`time.sleep` uses clock_nanosleep on Linux, so the wake-up is as good as the kernel's timer
slack (about 50 us). The last `spin_s` before a deadline is busy-waited when asked, which
trades CPU for jitter.
"""

from __future__ import annotations

import time


class DeadlineTicker:
    """Wait for tick k at `t0 + k * period_s` (monotonic seconds)."""

    def __init__(self, period_s: float, spin_s: float = 0.0) -> None:
        if period_s <= 0.0:
            raise ValueError("period must be positive")
        self.period_ns = int(round(period_s * 1e9))
        self.spin_ns = int(spin_s * 1e9)
        self.t0_ns = time.monotonic_ns()
        self.tick = 0

    def wait(self) -> float:
        """Sleep until the next deadline; returns how late (s) the wake-up was (>= 0)."""
        deadline = self.t0_ns + self.tick * self.period_ns
        self.tick += 1
        now = time.monotonic_ns()
        remaining = deadline - now - self.spin_ns
        if remaining > 0:
            time.sleep(remaining * 1e-9)
        while (now := time.monotonic_ns()) < deadline:
            pass
        return (now - deadline) * 1e-9
