"""Open-loop streaming of a trajectory as joint references, one per tick of a fixed rate.

The state machine is plain Python with the clock passed in, so every rule (limits,
staleness, duration monitoring, cancel, hold) is testable without a ROS graph or real time:

    IDLE --start--> STREAMING --last point--> SUCCEEDED (holds the last point)
                        |--cancel-----------> CANCELLED (holds the last reference)
                        '--violation--------> ABORTED   (holds the last valid reference)

Tick k streams the reference at t = k / rate (the end point included), so a late tick
sends its own point late rather than skipping it: no point is dropped or repeated, and
sequence numbers are consecutive. A real stall is caught by duration monitoring
(joint_trajectory_controller / MoveIt: last time_from_start x 1.1 + 0.5 s).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.execution.limits import JointLimits
from certgrasp_ros.execution.trajectory import JointTrajectory, points_at_rate


class StreamState(enum.Enum):
    IDLE = "idle"
    STREAMING = "streaming"
    SUCCEEDED = "succeeded"
    CANCELLED = "cancelled"
    ABORTED = "aborted"

    @property
    def active(self) -> bool:
        return self is StreamState.STREAMING


@dataclass(frozen=True)
class StreamSettings:
    rate_hz: float = 250.0  # EGM streams at 250 Hz
    state_timeout_s: float = 1.0  # joint states older than this count as lost
    duration_factor: float = 1.1  # duration monitoring, as joint_trajectory_controller
    duration_margin_s: float = 0.5
    velocity_tolerance: float = 1e-6  # relative slack on velocity limits (rounding)


@dataclass
class Reference:
    """One streamed command: sequence number, trajectory time and positions."""

    seq: int
    t: float
    positions: np.ndarray
    state: StreamState


@dataclass
class TrajectoryStreamer:
    """Produces the reference for each tick and decides when streaming must stop."""

    trajectory: JointTrajectory
    limits: JointLimits
    settings: StreamSettings = field(default_factory=StreamSettings)
    state: StreamState = StreamState.IDLE
    reason: str = ""
    seq: int = 0  # sequence number of the next reference
    streamed: int = 0  # trajectory points sent while STREAMING
    _tick: int = 0
    _start_time: float = 0.0
    _last: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.total = points_at_rate(self.trajectory.duration, self.settings.rate_hz)
        self._lower, self._upper, self._vmax = self.limits.arrays(self.trajectory.joint_names)
        self.deadline_s = (
            self.trajectory.duration * self.settings.duration_factor
            + self.settings.duration_margin_s
        )

    @property
    def progress(self) -> float:
        return self.streamed / self.total

    @property
    def last_reference(self) -> np.ndarray | None:
        return None if self._last is None else self._last.copy()

    def start(self, now: float) -> None:
        if self.state is not StreamState.IDLE:
            raise RuntimeError(f"streamer already used (state {self.state.value})")
        self.state = StreamState.STREAMING
        self._start_time = now

    def cancel(self, reason: str = "cancelled by request") -> None:
        if self.state.active:
            self._finish(StreamState.CANCELLED, reason)

    def abort(self, reason: str) -> None:
        if self.state.active:
            self._finish(StreamState.ABORTED, reason)

    def _finish(self, state: StreamState, reason: str) -> None:
        self.state = state
        self.reason = reason

    def step(self, now: float, state_age_s: float) -> Reference | None:
        """The reference to publish at this tick (None before start / nothing to hold).

        `state_age_s` is the age of the oldest needed joint state (inf when unknown).
        """
        if self.state is StreamState.IDLE:
            return None
        if self.state.active:
            self._check_running(now, state_age_s)
        if self.state.active:
            t = min(self._tick / self.settings.rate_hz, self.trajectory.duration)
            q = self.trajectory.sample(t)
            problem = self._limit_problem(q, t)
            if problem:
                self._finish(StreamState.ABORTED, problem)
            else:
                self._tick += 1
                self.streamed += 1
                self._last = q
                if self.streamed >= self.total:
                    self._finish(StreamState.SUCCEEDED, "trajectory finished")
                return self._emit(t, q)
        if self._last is None:
            return None
        return self._emit(self._tick / self.settings.rate_hz, self._last)

    def _emit(self, t: float, q: np.ndarray) -> Reference:
        ref = Reference(self.seq, t, q.copy(), self.state)
        self.seq += 1
        return ref

    def _check_running(self, now: float, state_age_s: float) -> None:
        timeout = self.settings.state_timeout_s
        if state_age_s > timeout:
            age = "never received" if state_age_s == float("inf") else f"{state_age_s:.2f} s old"
            self._finish(
                StreamState.ABORTED,
                f"joint states stale during streaming ({age}, timeout {timeout:g} s): "
                "the hardware stopped answering",
            )
            return
        elapsed = now - self._start_time
        if elapsed > self.deadline_s:
            self._finish(
                StreamState.ABORTED,
                f"execution took {elapsed:.2f} s, longer than the allowed {self.deadline_s:.2f} s "
                f"({self.trajectory.duration:.2f} s x {self.settings.duration_factor:g} + "
                f"{self.settings.duration_margin_s:g} s)",
            )

    def _limit_problem(self, q: np.ndarray, t: float) -> str:
        names = self.trajectory.joint_names
        below = np.flatnonzero(q < self._lower)
        above = np.flatnonzero(q > self._upper)
        if len(below):
            j = below[0]
            return (
                f"reference for joint '{names[j]}' at t={t:.3f} s is {q[j]:.4f}, "
                f"below its lower limit {self._lower[j]:.4f}"
            )
        if len(above):
            j = above[0]
            return (
                f"reference for joint '{names[j]}' at t={t:.3f} s is {q[j]:.4f}, "
                f"above its upper limit {self._upper[j]:.4f}"
            )
        if self._last is not None:
            velocity = np.abs(q - self._last) * self.settings.rate_hz
            over = np.flatnonzero(velocity > self._vmax * (1.0 + self.settings.velocity_tolerance))
            if len(over):
                j = over[0]
                return (
                    f"reference for joint '{names[j]}' at t={t:.3f} s moves at "
                    f"{velocity[j]:.3f}/s, above its velocity limit {self._vmax[j]:.3f}/s"
                )
        return ""
