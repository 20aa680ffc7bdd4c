"""Open-loop execution core (no ROS): trajectory validation and its certificate, limits,
start check, streaming, hardware watchdog."""

from certgrasp_ros.execution.certified_trajectory import (
    certification_problem,
    trajectory_digest,
)
from certgrasp_ros.execution.joint_state_monitor import JointStateMonitor, start_state_problem
from certgrasp_ros.execution.limits import JointLimit, JointLimits, limits_from_urdf
from certgrasp_ros.execution.streamer import (
    Reference,
    StreamSettings,
    StreamState,
    TrajectoryStreamer,
)
from certgrasp_ros.execution.ticker import DeadlineTicker
from certgrasp_ros.execution.trajectory import (
    JointTrajectory,
    TrajectoryError,
    points_at_rate,
    trajectory_from_plan,
    validate_trajectory,
)

__all__ = [
    "DeadlineTicker",
    "JointLimit",
    "JointLimits",
    "JointStateMonitor",
    "JointTrajectory",
    "Reference",
    "StreamSettings",
    "StreamState",
    "TrajectoryError",
    "TrajectoryStreamer",
    "certification_problem",
    "limits_from_urdf",
    "points_at_rate",
    "start_state_problem",
    "trajectory_digest",
    "trajectory_from_plan",
    "validate_trajectory",
]
