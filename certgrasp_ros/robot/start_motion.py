"""Getting the robot to a trajectory's first point: the ready posture and a joint-space move.

A planned `joint_trajectory` starts at the approach pose above the first waypoint. An
executor whose robot is elsewhere (e.g. at the ready posture) can prepend a straight
joint-space move, timed with the same trapezoid and velocity limits. That move is free space:
only joint limits and velocities are guaranteed, no collision checking.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.robot.config import RobotConfig, load_robot_config
from certgrasp_ros.robot.joint_trajectory import velocity_limits
from certgrasp_ros.robot.model import RobotModel
from certgrasp_ros.robot.time_parametrization import segment_times

_MAX_JOINT_STEP = 0.02  # rad (or m) between points of the move, so the trapezoid is resolved


def ready_positions(cfg: RobotConfig | str) -> dict[str, float]:
    """Joint name -> value of the ready posture (the arms' IK seeds, grippers half open), in
    trajectory joint order; a natural initial state for mock hardware."""
    robot = RobotModel(load_robot_config(cfg))
    q = robot.seed_configuration()[robot.joint_indices()]
    return dict(zip(robot.joint_names(), (float(v) for v in q), strict=True))


def prepend_move_from(
    joint_trajectory: dict, current: Mapping[str, float] | Sequence[float], cfg: RobotConfig | str
) -> dict:
    """A copy of `joint_trajectory` starting at `current` (name -> value, or values in
    joint_names order), then moving in joint space to the original first point."""
    cfg = load_robot_config(cfg)
    robot = RobotModel(cfg)
    names = list(joint_trajectory["joint_names"])
    if names != robot.joint_names():
        raise InputError(f"joint_names differ from {cfg.name}'s")
    if isinstance(current, Mapping):
        missing = [n for n in names if n not in current]
        if missing:
            raise InputError(f"current state lacks joints: {', '.join(missing)}")
        q0 = np.array([float(current[n]) for n in names])
    else:
        q0 = np.asarray(current, float)
        if q0.shape != (len(names),):
            raise InputError(f"current state needs {len(names)} values, got {q0.size}")
    idx = robot.joint_indices()
    lower, upper = robot.model.lowerPositionLimit[idx], robot.model.upperPositionLimit[idx]
    outside = np.flatnonzero((q0 < lower - 1e-9) | (q0 > upper + 1e-9))
    if outside.size:
        raise InputError(
            f"current {names[outside[0]]} = {q0[outside[0]]:.4f} is outside its limits"
        )
    points = joint_trajectory["points"]
    q1 = np.asarray(points[0]["positions"], float)
    n = max(1, int(np.ceil(np.max(np.abs(q1 - q0)) / _MAX_JOINT_STEP)))
    s = np.linspace(0.0, 1.0, n + 1)
    qs = q0 + s[:, None] * (q1 - q0)
    times = segment_times(qs, s, velocity_limits(robot), cfg.trajectory.accel_time)
    shift = float(times[-1])
    move = [
        {"positions": [float(v) for v in q], "time_from_start": float(t)}
        for q, t in zip(qs[:-1], times[:-1], strict=True)
    ]
    rest = [
        {"positions": list(p["positions"]), "time_from_start": p["time_from_start"] + shift}
        for p in points
    ]
    if not move or shift <= 0.0:  # already there
        return {"joint_names": names, "points": rest}
    return {"joint_names": names, "points": move + rest}
