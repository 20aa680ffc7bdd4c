"""Does the joint trajectory the robot will execute follow the certified finger paths?

The certificate is about finger waypoints joined by straight segments; the robot executes a
plan's `joint_trajectory`, streamed as linear joint-space interpolation at the robot's
stream rate. This check reads only the plan file (waypoints, goal, finger radius, robot
name, joint trajectory) and the robot's shipped configuration and URDF, never what the
planner computed alongside (its IK samples, its `kinematics` summary):

  1. the trajectory is resampled exactly as the executor streams it (t = k / rate and the
     end point; the trajectory's own points are kept too, so every waypoint is met);
  2. `robot.joint_trajectory.check_joint_trajectory` puts every sample through forward
     kinematics: each finger within the robot's `position_tolerance` of the planned path
     (approach, the straight segments between waypoints in order, retreat), the joint-space
     midpoint of consecutive samples too, grippers vertical, joint limits, hand clearance,
     velocities;
  3. the plan's finger radius is the robot's (the certificate holds for that radius only).

The result carries the trajectory's digest (execution.certified_trajectory), which the
executor compares with the trajectory it received before streaming it.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.execution.certified_trajectory import trajectory_digest
from certgrasp_ros.execution.trajectory import stream_samples, trajectory_from_plan


@dataclass
class TrajectoryCheck:
    """The verdict on a plan's joint trajectory (`matches` False: the reason says why)."""

    matches: bool
    reason: str
    sha256: str
    rate_hz: float
    points: int  # points of the trajectory
    samples: int  # configurations checked by forward kinematics (with the midpoints)
    check_time_s: float
    summary: dict = field(default_factory=dict)  # worst errors (check_joint_trajectory)

    def to_dict(self) -> dict:
        return {
            "matches_fingers": self.matches,
            "reason": self.reason,
            "sha256": self.sha256,
            "rate_hz": self.rate_hz,
            "points": self.points,
            "samples_checked": self.samples,
            "check_time_s": round(self.check_time_s, 3),
            **self.summary,
        }


def _robot_config(plan: dict):
    """The shipped configuration the plan names (InputError for anything else: a robot
    file next to the plan could widen the tolerances this check trusts)."""
    from certgrasp_ros.paths import config_path
    from certgrasp_ros.robot.config import load_robot_config

    name = plan.get("robot")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_-]+", name):
        raise InputError(
            f"plan has a joint_trajectory but its 'robot' is {name!r}, not the name of a "
            "shipped robot configuration (config/<robot>.yaml)"
        )
    if not config_path(f"{name}.yaml").is_file():
        raise InputError(f"plan robot {name!r}: no shipped config/{name}.yaml")
    return load_robot_config(name)


def check_plan_trajectory(plan: dict) -> TrajectoryCheck | None:
    """Check `plan["joint_trajectory"]` against the plan's finger paths (None: the plan has no
    joint trajectory). InputError for a malformed trajectory or an unknown robot."""
    if plan.get("joint_trajectory") is None:
        return None
    if not isinstance(plan["joint_trajectory"], dict):
        raise InputError("plan joint_trajectory must be an object with joint_names and points")
    from certgrasp_ros.robot.errors import KinematicsError
    from certgrasp_ros.robot.joint_trajectory import check_joint_trajectory

    t0 = time.perf_counter()
    traj = trajectory_from_plan(plan)  # TrajectoryError (an InputError) names a bad field
    cfg = _robot_config(plan)
    rate = float(cfg.stream_rate_hz)
    digest = trajectory_digest(traj)

    def verdict(matches: bool, reason: str, samples: int = 0, summary: dict | None = None):
        return TrajectoryCheck(
            matches,
            reason,
            digest,
            rate,
            len(traj.times),
            samples,
            time.perf_counter() - t0,
            summary or {},
        )

    radius = plan.get("finger_radius")
    if not isinstance(radius, int | float) or abs(float(radius) - cfg.finger_radius) > 1e-6:
        return verdict(
            False,
            f"the plan is certified for {radius!r} m fingers, {cfg.name}'s "
            f"are {cfg.finger_radius:g} m",
        )
    sampled = stream_samples(traj, rate)
    resampled = {
        "waypoints": plan.get("waypoints"),
        "goal": plan.get("goal", (0.0, 0.0, 0.0)),
        "joint_trajectory": sampled.as_dict(),
    }
    checked = 2 * len(sampled.times) - 1  # samples and the midpoints between them
    try:
        summary = check_joint_trajectory(resampled, cfg)
    except (KinematicsError, InputError) as exc:
        return verdict(False, _at_times(str(exc), sampled.times), checked)
    return verdict(True, "", checked, summary)


def _at_times(message: str, times: np.ndarray) -> str:
    """check_joint_trajectory counts resampled points; say the stream time instead."""

    def at(match: re.Match) -> str:
        k = int(match.group(1))
        return f"trajectory at t = {times[k]:.3f} s" if k < len(times) else match.group(0)

    return re.sub(r"trajectory point (\d+)", at, message)


def add_trajectory_check(certificate: dict, check: TrajectoryCheck | None) -> dict:
    """`certificate` (a Certificate.to_dict()) with the trajectory verdict folded in: the
    check `trajectory_matches_fingers`, the `trajectory` entry (digest, rate, worst errors),
    and certified only if the trajectory matches too."""
    out = dict(certificate)
    if check is None:
        return out
    out["trajectory_matches_fingers"] = check.matches
    out["trajectory"] = check.to_dict()
    if not check.matches:
        out["certified"] = False
        out["reasons"] = [*out.get("reasons", []), mismatch_reason(check)]
    return out


def mismatch_reason(check: TrajectoryCheck) -> str:
    return f"the joint trajectory does not follow the certified finger paths: {check.reason}"
