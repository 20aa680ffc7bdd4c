"""Plan dicts and executor state <-> ROS common-interface messages (the nodes' only glue).

No custom interfaces exist (the PyPI wheels cannot build them), so a certificate travels as
a diagnostic_msgs/DiagnosticArray of key/values, a plan as a trajectory_msgs/JointTrajectory
plus a visualization_msgs/MarkerArray. The planner stamps the trajectory and the certificate
with the same time, which is how the executor knows they belong together.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg
from trajectory_msgs.msg import JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from certgrasp_ros.execution.certified_trajectory import time_ns
from certgrasp_ros.execution.trajectory import JointTrajectory, validate_trajectory
from certgrasp_ros.plan_file import certified_box
from certgrasp_ros.rotations import rotation_from_rpy

CERTIFICATE_STATUS_NAME = "certgrasp/certificate"
GOAL_FRAME = "certgrasp_goal"


def duration_msg(seconds: float) -> Duration:
    """`seconds` rounded to whole nanoseconds (as the certificate's trajectory digest counts
    them), carried into `sec` when they round up to a full second."""
    sec, nanosec = divmod(time_ns(seconds), 1_000_000_000)
    return Duration(sec=int(sec), nanosec=int(nanosec))


def to_seconds(stamp: Time | Duration) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def time_msg(nanoseconds: int) -> Time:
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


# --- trajectories -------------------------------------------------------------------------


def joint_trajectory_msg(
    traj: JointTrajectory, stamp: Time, frame_id: str = ""
) -> JointTrajectoryMsg:
    msg = JointTrajectoryMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.joint_names = list(traj.joint_names)
    for t, q in zip(traj.times, traj.positions, strict=True):
        msg.points.append(
            JointTrajectoryPoint(positions=[float(v) for v in q], time_from_start=duration_msg(t))
        )
    return msg


def trajectory_from_msg(
    msg: JointTrajectoryMsg, known_joints: Sequence[str] | None = None
) -> JointTrajectory:
    """Validated trajectory from a message (raises TrajectoryError on a bad one)."""
    return validate_trajectory(
        list(msg.joint_names),
        [to_seconds(p.time_from_start) for p in msg.points],
        [list(p.positions) for p in msg.points],
        known_joints,
    )


def joint_state_msg(
    names: Sequence[str], positions: Sequence[float], stamp: Time, frame_id: str = ""
) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in positions]
    return msg


# --- diagnostics --------------------------------------------------------------------------


def _flatten(prefix: str, value: object, out: list[KeyValue]) -> None:
    if hasattr(value, "item") and not isinstance(value, str | bytes):  # numpy scalars
        try:
            value = value.item()
        except (TypeError, ValueError):
            pass
    if isinstance(value, Mapping):
        for key, sub in value.items():
            _flatten(f"{prefix}.{key}" if prefix else str(key), sub, out)
    elif isinstance(value, bool) or value is None:
        out.append(KeyValue(key=prefix, value=json.dumps(value)))
    elif isinstance(value, float):
        out.append(KeyValue(key=prefix, value=repr(float(value))))
    elif isinstance(value, int):
        out.append(KeyValue(key=prefix, value=str(int(value))))
    elif isinstance(value, str):
        out.append(KeyValue(key=prefix, value=value))
    else:  # lists: one JSON value, readable in rqt and parseable back
        out.append(KeyValue(key=prefix, value=json.dumps(value, default=_json_default)))


def _json_default(value: object) -> object:
    if hasattr(value, "tolist"):
        return value.tolist()
    return float(value)


def status_msg(
    name: str,
    level: bytes,
    message: str,
    values: Mapping[str, object],
    stamp: Time,
    hardware_id: str = "",
) -> DiagnosticArray:
    """One DiagnosticStatus in an array; nested dicts become dotted keys."""
    kv: list[KeyValue] = []
    _flatten("", dict(values), kv)
    array = DiagnosticArray()
    array.header.stamp = stamp
    array.status.append(
        DiagnosticStatus(
            level=level, name=name, message=message, hardware_id=hardware_id, values=kv
        )
    )
    return array


def status_values(array: DiagnosticArray, name: str | None = None) -> dict[str, str]:
    """Key/values of the first status (or the one called `name`)."""
    for status in array.status:
        if name is None or status.name == name:
            return {kv.key: kv.value for kv in status.values}
    return {}


def certificate_msg(plan: Mapping, stamp: Time) -> DiagnosticArray:
    """The plan's certificate (and solver statistics) as key/values; level OK iff certified."""
    cert = dict(plan.get("certificate") or {})
    certified = bool(cert.get("certified"))
    values: dict[str, object] = {"certificate": cert, "solver": dict(plan.get("solver") or {})}
    obj = plan.get("object") or {}
    values["object"] = obj.get("name", "") if isinstance(obj, Mapping) else ""
    reasons = cert.get("reasons") or []
    message = "certified" if certified else "not certified: " + "; ".join(map(str, reasons))
    level = DiagnosticStatus.OK if certified else DiagnosticStatus.ERROR
    return status_msg(CERTIFICATE_STATUS_NAME, level, message, values, stamp)


def certificate_is_certified(array: DiagnosticArray) -> bool:
    values = status_values(array, CERTIFICATE_STATUS_NAME)
    return values.get("certificate.certified") == "true"


# --- markers ------------------------------------------------------------------------------


def _plane_to_frame(plan: Mapping) -> tuple[str, np.ndarray, np.ndarray]:
    """(frame_id, R, p): grasp-plane points go to the robot base if the plan says where."""
    grasp = plan.get("grasp_frame")
    if isinstance(grasp, Mapping) and "xyz" in grasp:
        return (
            "yumi_base_link",
            rotation_from_rpy(grasp.get("rpy", [0, 0, 0])),
            np.asarray(grasp["xyz"], float),
        )
    return GOAL_FRAME, np.eye(3), np.zeros(3)


def _line_marker(
    ns: str,
    mid: int,
    frame: str,
    stamp: Time,
    pts: np.ndarray,
    color: tuple,
    width: float,
    closed: bool,
) -> Marker:
    m = Marker(ns=ns, id=mid, type=Marker.LINE_STRIP, action=Marker.ADD)
    m.header.frame_id = frame
    m.header.stamp = stamp
    m.pose.orientation.w = 1.0
    m.scale.x = width
    m.color = ColorRGBA(r=color[0], g=color[1], b=color[2], a=1.0)
    seq = list(pts) + ([pts[0]] if closed and len(pts) else [])
    m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in seq]
    return m


def markers_msg(plan: Mapping, stamp: Time) -> MarkerArray:
    """Object outline (goal pose), each finger's path, and the Q0 translation box."""
    frame, R, p = _plane_to_frame(plan)

    def lift(xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, float).reshape(-1, 2)
        return np.c_[xy, np.zeros(len(xy))] @ R.T + p

    array = MarkerArray()
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame
    array.markers.append(clear)
    for i, piece in enumerate((plan.get("object") or {}).get("pieces", [])):
        array.markers.append(
            _line_marker("object", i, frame, stamp, lift(piece), (0.2, 0.4, 1.0), 0.002, True)
        )
    waypoints = np.asarray(plan.get("waypoints") or [], float)
    if waypoints.ndim == 3:
        for f in range(waypoints.shape[1]):
            array.markers.append(
                _line_marker(
                    "finger_paths",
                    f,
                    frame,
                    stamp,
                    lift(waypoints[:, f, :]),
                    (1.0, 0.5, 0.0),
                    0.0015,
                    False,
                )
            )
    box = certified_box(plan.get("certificate")) or {}
    if "x" in box and "y" in box:
        (x1, x2), (y1, y2) = box["x"], box["y"]
        corners = np.array([[x1, y1], [x2, y1], [x2, y2], [x1, y2]])
        array.markers.append(
            _line_marker("q0", 0, frame, stamp, lift(corners), (0.1, 0.8, 0.2), 0.001, True)
        )
    return array
