"""Joint trajectories as the executor sees them: validated like joint_trajectory_controller.

A trajectory is accepted only if it could be streamed unambiguously: known, unique joint
names, one position per joint at every point, finite numbers and strictly increasing
`time_from_start`. Between points the reference is linearly interpolated, which is how the
planner's finger waypoints are meant to be followed (straight segments).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from certgrasp_ros.errors import InputError


class TrajectoryError(InputError):
    """A trajectory that must not be executed (the message says which rule it breaks)."""


@dataclass(frozen=True)
class JointTrajectory:
    """Validated trajectory: `positions[k]` (rad or m) at `times[k]` (s from start)."""

    joint_names: tuple[str, ...]
    times: np.ndarray  # (K,) strictly increasing, times[0] >= 0
    positions: np.ndarray  # (K, n)

    @property
    def duration(self) -> float:
        """Time of the last point (s): the nominal execution time."""
        return float(self.times[-1])

    @property
    def start(self) -> np.ndarray:
        return self.positions[0]

    @property
    def end(self) -> np.ndarray:
        return self.positions[-1]

    def sample(self, t: float) -> np.ndarray:
        """Reference at time `t` (s): linear between points, clamped to the first/last point."""
        if t <= self.times[0]:
            return self.positions[0].copy()
        if t >= self.times[-1]:
            return self.positions[-1].copy()
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        t0, t1 = self.times[k], self.times[k + 1]
        a = (t - t0) / (t1 - t0)
        return (1.0 - a) * self.positions[k] + a * self.positions[k + 1]

    def as_dict(self) -> dict:
        """The plan file's `joint_trajectory` layout."""
        return {
            "joint_names": list(self.joint_names),
            "points": [
                {"positions": [float(v) for v in q], "time_from_start": float(t)}
                for t, q in zip(self.times, self.positions, strict=True)
            ],
        }


def validate_trajectory(
    joint_names: Sequence[str],
    times: Sequence[float],
    positions: Sequence[Sequence[float]],
    known_joints: Iterable[str] | None = None,
) -> JointTrajectory:
    """Check a trajectory against joint_trajectory_controller's acceptance rules.

    Raises TrajectoryError naming the first broken rule; returns the validated trajectory.
    """
    names = tuple(str(n) for n in joint_names)
    if not names:
        raise TrajectoryError("trajectory has no joint names")
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise TrajectoryError(f"joint '{name}' appears twice in the trajectory")
        seen.add(name)
    if known_joints is not None:
        known = set(known_joints)
        for name in names:
            if name not in known:
                raise TrajectoryError(f"joint '{name}' is not a joint of the robot")
    if len(times) == 0:
        raise TrajectoryError("trajectory has no points")
    if len(times) != len(positions):
        raise TrajectoryError(
            f"trajectory has {len(times)} times but {len(positions)} position vectors"
        )
    for k, q in enumerate(positions):
        if len(q) != len(names):
            raise TrajectoryError(f"point {k} has {len(q)} positions for {len(names)} joints")
    t = np.asarray(times, dtype=float)
    q = np.asarray(positions, dtype=float).reshape(len(times), len(names))
    if not np.all(np.isfinite(t)):
        raise TrajectoryError("trajectory has a non-finite time_from_start")
    bad = np.argwhere(~np.isfinite(q))
    if len(bad):
        k, j = bad[0]
        raise TrajectoryError(f"point {k} has a non-finite position for joint '{names[j]}'")
    if t[0] < 0.0:
        raise TrajectoryError(f"time_from_start of point 0 is negative ({t[0]:.3f} s)")
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0)) + 1
        raise TrajectoryError(
            f"time_from_start is not strictly increasing at point {k} "
            f"({t[k - 1]:.4f} s then {t[k]:.4f} s)"
        )
    if len(t) == 1 and t[0] == 0.0:
        raise TrajectoryError("a single-point trajectory needs time_from_start > 0")
    return JointTrajectory(joint_names=names, times=t, positions=q)


def trajectory_from_plan(
    plan: Mapping, known_joints: Iterable[str] | None = None
) -> JointTrajectory:
    """Validated trajectory from a plan dict's `joint_trajectory` (plan file layout)."""
    jt = plan.get("joint_trajectory")
    if not isinstance(jt, Mapping):
        raise TrajectoryError("plan has no joint_trajectory (plan it with --robot yumi)")
    points = jt.get("points") or []
    try:
        times = [float(p["time_from_start"]) for p in points]
        positions = [list(map(float, p["positions"])) for p in points]
    except (KeyError, TypeError, ValueError) as exc:
        raise TrajectoryError(f"plan joint_trajectory point is malformed: {exc}") from None
    return validate_trajectory(jt.get("joint_names") or [], times, positions, known_joints)


def max_segment_velocity(traj: JointTrajectory) -> np.ndarray:
    """Largest |dq/dt| (per joint) over the linear segments; zeros for one point."""
    if len(traj.times) < 2:
        return np.zeros(len(traj.joint_names))
    dq = np.abs(np.diff(traj.positions, axis=0))
    dt = np.diff(traj.times)[:, None]
    return (dq / dt).max(axis=0)


def points_at_rate(duration: float, rate_hz: float) -> int:
    """Number of references streamed for a trajectory: t = 0, 1/rate, ... and the end point."""
    return int(math.ceil(duration * rate_hz - 1e-9)) + 1


_KNOT_GAP_S = 1e-9  # s: a stream sample this close to a trajectory point is that point


def stream_samples(traj: JointTrajectory, rate_hz: float) -> JointTrajectory:
    """The configurations the executor streams (t = k / rate, the end point) together with
    the trajectory's own points, in time order."""
    n = points_at_rate(traj.duration, rate_hz)
    stream = np.minimum(np.arange(n) / rate_hz, traj.duration)
    knots = traj.times
    near = np.min(np.abs(stream[:, None] - knots[None, :]), axis=1) <= _KNOT_GAP_S
    times = np.union1d(knots, stream[~near])
    times = times[times >= knots[0]]  # before its first point the stream holds that point
    positions = np.column_stack(
        [np.interp(times, knots, traj.positions[:, j]) for j in range(traj.positions.shape[1])]
    )
    return JointTrajectory(traj.joint_names, times, positions)
