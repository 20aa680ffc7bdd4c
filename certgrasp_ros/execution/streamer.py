"""Open-loop streaming of a trajectory as joint references, one per tick of a fixed rate.

The state machine is plain Python with the clock passed in, so every rule (limits,
hardware watchdog, duration monitoring, goal check, cancel, hold) is testable without a ROS
graph or real time:

    IDLE --start--> STREAMING --last point--> (settling) --at the goal, stopped--> SUCCEEDED
                        |--cancel--------------------------------------------> CANCELLED
                        '--violation-----------------------------------------> ABORTED

Tick k streams the reference at t = k / rate (the end point included), so a late tick
sends its own point late rather than skipping it: no point is dropped or repeated, and
sequence numbers are consecutive. A real stall is caught by duration monitoring
(joint_trajectory_controller / MoveIt: last time_from_start x 1.1 + 0.5 s).

The hardware is watched in stream cycles, as EGM ends a session after a few lost messages
and ros2_control fails a cycle whose hardware read fails: no new joint state for
`state_timeout_cycles` periods aborts, and so does a state that stops changing while the
reference moves on (more than `stalled_motion` away from where it was at the state's last
change, for `stalled_cycles` periods).
After the last point the end is held until the measured state is within `goal_tolerance`
of it with every joint slower than `stopped_velocity_tolerance` (SUCCEEDED), or aborts
when that has not happened `goal_time_s` after the last point (joint_trajectory_controller's
`constraints.goal_time`; 0: no such limit, duration monitoring still ends the wait).
"""

from __future__ import annotations

import collections
import enum
from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.execution.limits import JointLimits
from certgrasp_ros.execution.trajectory import JointTrajectory, points_at_rate

_VELOCITY_WINDOW = 5  # ticks: the measured velocity is a finite difference over these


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
    state_timeout_cycles: int = 5  # no new joint state for this many stream periods: lost
    stalled_cycles: int = 25  # an unchanged state for this many periods while ...
    stalled_motion: float = 0.002  # ... the reference moved more than this (rad): not following
    goal_tolerance: float = 0.01  # final |state - end| per joint (rad, m); 0: not checked
    stopped_velocity_tolerance: float = 0.01  # joint_trajectory_controller's default; 0: off
    goal_time_s: float = 0.5  # time after the last point to reach the goal; 0: no limit
    duration_factor: float = 1.1  # duration monitoring, as joint_trajectory_controller
    duration_margin_s: float = 0.5
    velocity_tolerance: float = 1e-6  # relative slack on velocity limits (rounding)

    @property
    def state_timeout_s(self) -> float:
        return self.state_timeout_cycles / self.rate_hz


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
    max_state_age_s: float = 0.0  # oldest joint state seen at a tick while STREAMING
    _tick: int = 0
    _start_time: float = 0.0
    _last: np.ndarray | None = None
    _end_time: float | None = None  # when the last point was streamed (settling since)

    def __post_init__(self) -> None:
        self.total = points_at_rate(self.trajectory.duration, self.settings.rate_hz)
        self._lower, self._upper, self._vmax = self.limits.arrays(self.trajectory.joint_names)
        self.deadline_s = (
            self.trajectory.duration * self.settings.duration_factor
            + self.settings.duration_margin_s
        )
        self._measured: collections.deque = collections.deque(maxlen=_VELOCITY_WINDOW + 1)
        self._changed_tick = 0  # tick at which the measured state last changed
        self._reference_at_change = self.trajectory.start.copy()  # the reference then
        self._departed_tick: int | None = None  # since when it is stalled_motion away

    @property
    def settling(self) -> bool:
        """Every point streamed, the end held until the state reaches it."""
        return self.state.active and self._end_time is not None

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

    def step(
        self, now: float, state_age_s: float, measured: np.ndarray | None = None
    ) -> Reference | None:
        """The reference to publish at this tick (None before start / nothing to hold).

        `state_age_s` is the age of the oldest needed joint state (inf when unknown) and
        `measured` the latest joint state in trajectory order (None while any is unknown).
        """
        if self.state is StreamState.IDLE:
            return None
        if self.state.active:
            self._check_running(now, state_age_s)
        if self.state.active:
            self._watch_state(measured)
        if self.state.active and self._end_time is not None:
            self._check_goal(now, measured)
        elif self.state.active:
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
                    self._end_time = now
                    self._check_goal(now, measured)
                return self._emit(t, q)
        if self._last is None:
            return None
        return self._emit(self._tick / self.settings.rate_hz, self._last)

    def _emit(self, t: float, q: np.ndarray) -> Reference:
        ref = Reference(self.seq, t, q.copy(), self.state)
        self.seq += 1
        return ref

    def _check_running(self, now: float, state_age_s: float) -> None:
        cfg = self.settings
        timeout = cfg.state_timeout_s
        self.max_state_age_s = max(self.max_state_age_s, state_age_s)
        if state_age_s > timeout:
            if state_age_s == float("inf"):
                age = "never received"
            else:
                age = f"{1e3 * state_age_s:.0f} ms old, {state_age_s * cfg.rate_hz:.1f} cycles"
            self._finish(
                StreamState.ABORTED,
                f"joint states stale during streaming ({age}; watchdog "
                f"{cfg.state_timeout_cycles} cycles = {1e3 * timeout:g} ms at "
                f"{cfg.rate_hz:g} Hz): the hardware stopped answering",
            )
            return
        elapsed = now - self._start_time
        if elapsed > self.deadline_s:
            unmet = ""
            if self._end_time is not None:
                latest = self._measured[-1] if self._measured else None
                unmet = f"; the goal was not reached: {self._goal_problem(latest)}"
            self._finish(
                StreamState.ABORTED,
                f"execution took {elapsed:.2f} s, longer than the allowed {self.deadline_s:.2f} s "
                f"({self.trajectory.duration:.2f} s x {self.settings.duration_factor:g} + "
                f"{self.settings.duration_margin_s:g} s){unmet}",
            )

    def _watch_state(self, measured: np.ndarray | None) -> None:
        """Abort when the measured state has not changed although the reference has been
        more than `stalled_motion` away from where it was at the state's last change for
        `stalled_cycles` ticks: a robot lagging fewer ticks than that (after a dwell, too)
        changes before then; a dead or disconnected one never does."""
        if measured is None:
            return
        measured = np.asarray(measured, dtype=float)
        reference = self._last if self._last is not None else self.trajectory.start
        previous = self._measured[-1] if self._measured else None
        self._measured.append(measured.copy())
        if previous is None or np.any(measured != previous):
            self._changed_tick = self._tick
            self._reference_at_change = reference.copy()
            self._departed_tick = None
            return
        cfg = self.settings
        moved = np.abs(reference - self._reference_at_change)
        j = int(np.argmax(moved))
        if cfg.stalled_cycles <= 0 or moved[j] <= cfg.stalled_motion:
            return
        if self._departed_tick is None:
            self._departed_tick = self._tick
        away = self._tick - self._departed_tick
        if away >= cfg.stalled_cycles:
            frozen = self._tick - self._changed_tick
            self._finish(
                StreamState.ABORTED,
                f"joint states stopped changing while the command moves: the state has not "
                f"changed for {frozen} cycles ({1e3 * frozen / cfg.rate_hz:.0f} ms), "
                f"{away} of them with the reference of joint "
                f"'{self.trajectory.joint_names[j]}' more than {cfg.stalled_motion:g} away "
                f"(now {moved[j]:.4f}): the hardware is not following",
            )

    def _check_goal(self, now: float, measured: np.ndarray | None) -> None:
        """After the last point: SUCCEEDED once at the goal and stopped, ABORTED after
        goal_time (joint_trajectory_controller's goal tolerances)."""
        cfg = self.settings
        problem = self._goal_problem(measured)
        if not problem:
            self._finish(StreamState.SUCCEEDED, "trajectory finished: the state is at the goal")
            return
        waited = now - self._end_time
        if cfg.goal_time_s > 0.0 and waited > cfg.goal_time_s:
            self._finish(
                StreamState.ABORTED,
                f"goal tolerance violated {waited:.2f} s after the last point (goal_time "
                f"{cfg.goal_time_s:g} s): {problem}",
            )

    def _goal_problem(self, measured: np.ndarray | None) -> str:
        """Why the measured state is not at the end point and stopped ('' when it is)."""
        cfg = self.settings
        if cfg.goal_tolerance <= 0.0 and cfg.stopped_velocity_tolerance <= 0.0:
            return ""
        if measured is None:
            return "no joint state for every trajectory joint"
        names = self.trajectory.joint_names
        if cfg.goal_tolerance > 0.0:
            error = np.abs(np.asarray(measured, dtype=float) - self.trajectory.end)
            j = int(np.argmax(error))
            if error[j] > cfg.goal_tolerance:
                return (
                    f"joint '{names[j]}' is {error[j]:.4f} from the goal (goal_tolerance "
                    f"{cfg.goal_tolerance:g})"
                )
        if cfg.stopped_velocity_tolerance > 0.0:
            if len(self._measured) <= _VELOCITY_WINDOW:
                return "not enough joint states yet to tell whether the robot stopped"
            window = _VELOCITY_WINDOW / cfg.rate_hz
            speed = np.abs(self._measured[-1] - self._measured[0]) / window
            j = int(np.argmax(speed))
            if speed[j] > cfg.stopped_velocity_tolerance:
                return (
                    f"joint '{names[j]}' still moves at {speed[j]:.4f}/s "
                    f"(stopped_velocity_tolerance {cfg.stopped_velocity_tolerance:g})"
                )
        return ""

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
