"""The parameters of every certgrasp node: one table per node, the single source of truth.

Each node declares exactly its table (`node_support.declare_all`: description, range and
read-only flag become the rclpy descriptor, so `ros2 param describe` shows them and a bad
value set at run time is rejected). The shipped `config/<node>.params.yaml` files and the
tables in docs/ros.md and docs/perception.md list the same names and defaults; a plain test
(test/test_node_parameters.py) compares them, which is why this module imports no rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from certgrasp_ros.api import WIDEST_FIRST

#: certgrasp_ros.planner.program.SOLVERS, without importing the planner into the node.
SOLVERS = ("highs", "gurobi", "bonmin")
#: certgrasp_ros.perception.detection.REFINE_METHODS, without importing OpenCV here.
REFINE_CHOICES = ("edge", "apriltag", "subpix", "contour", "none")


@dataclass(frozen=True)
class Unset:
    """No default: the parameter has no value unless one is given (declared by its ROS type,
    `string_array` or `double_array`)."""

    type: str


@dataclass(frozen=True)
class FromConfig:
    """The default is read at start-up from the perception config file (config/apriltag.yaml
    or the `config_file` parameter), at `key` (dotted path in that YAML)."""

    key: str


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: what `ros2 param describe` shows and the node enforces."""

    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    constraints: str = ""


def settable(specs: tuple[ParamSpec, ...]) -> frozenset[str]:
    """Names of the parameters a running node lets `ros2 param set` change."""
    return frozenset(s.name for s in specs if not s.read_only)


PLANNER = (
    ParamSpec("object", "square", "Object to grasp: a benchmark name, a file, or file#name"),
    ParamSpec("goal_x", 0.0, "Goal x of the object in the grasp frame (m)", -1.0, 1.0),
    ParamSpec("goal_y", 0.0, "Goal y of the object in the grasp frame (m)", -1.0, 1.0),
    ParamSpec(
        "goal_yaw", 0.0, "Goal yaw of the object in the grasp frame (rad)", -math.pi, math.pi
    ),
    ParamSpec(
        "use_detected_pose",
        False,
        "Take the goal from the latest /object_pose instead of goal_x/y/yaw",
    ),
    ParamSpec(
        "detected_pose_timeout_s",
        5.0,
        "A detected pose older than this is refused (s)",
        0.1,
        3600.0,
    ),
    ParamSpec("steps", 5, "Time steps N_T of the finger trajectory", 3, 20),
    ParamSpec(
        "theta_range_deg",
        0.0,
        "Requested rotational range +-theta of Q0 (deg); 0: the widest of "
        + ", ".join(f"{t:g}" for t in WIDEST_FIRST)
        + " that certifies, each with time_limit_s",
        0.0,
        59.0,
    ),
    ParamSpec(
        "q0_box",
        "",
        "Initial poses the plan must certify, 'x1,x2,y1,y2,th1,th2' (m, deg) around the "
        "goal; '' for none",
    ),
    ParamSpec("solver", "highs", "MILP solver", constraints="one of: " + ", ".join(SOLVERS)),
    ParamSpec("time_limit_s", 60.0, "Planner time limit per call (s)", 1.0, 3600.0),
    ParamSpec(
        "time_limit_grace_s",
        30.0,
        "Extra time for verification and IK before a call is ended (s)",
        1.0,
        600.0,
    ),
    ParamSpec("output_dir", "out/plans", "Directory for plan files"),
    ParamSpec(
        "plan_file",
        "",
        "Precomputed plan to load instead of planning "
        "(published only if the verifier certifies it again)",
    ),
    ParamSpec("robot", "yumi", "Robot configuration (config/<robot>.yaml)", read_only=True),
)

EXECUTOR = (
    ParamSpec(
        "stream_rate_hz", 250.0, "Joint reference stream rate (Hz); EGM uses 250", 1.0, 1000.0
    ),
    ParamSpec(
        "joint_state_timeout_s",
        1.0,
        "Refuse to start without a full joint state this recent (s), as MoveIt",
        0.01,
        10.0,
    ),
    ParamSpec(
        "state_timeout_cycles",
        5,
        "While streaming, abort when no new joint state came for this many stream "
        "periods (EGM ends a session after a few lost messages)",
        1,
        1000,
    ),
    ParamSpec(
        "stalled_state_cycles",
        25,
        "Abort when the joint state has not changed for this many stream periods while "
        "the reference moved more than stalled_motion; 0 disables",
        0,
        10000,
    ),
    ParamSpec(
        "stalled_motion",
        0.002,
        "Reference motion (rad, m) over stalled_state_cycles that a frozen state must not miss",
        0.0,
        1.0,
    ),
    ParamSpec(
        "goal_tolerance",
        0.01,
        "Succeed only with every joint this close to the end point (rad, m); 0: not "
        "checked (joint_trajectory_controller's constraints.<joint>.goal)",
        0.0,
        1.0,
    ),
    ParamSpec(
        "stopped_velocity_tolerance",
        0.01,
        "Succeed only with every joint slower than this (rad/s, m/s); 0: not checked",
        0.0,
        10.0,
    ),
    ParamSpec(
        "goal_time",
        0.5,
        "Abort when the goal is not reached this long after the last point (s); 0: no "
        "limit but duration monitoring (joint_trajectory_controller's "
        "constraints.goal_time)",
        0.0,
        60.0,
    ),
    ParamSpec(
        "allowed_start_tolerance",
        0.01,
        "Max |start point - current state| per joint (rad); 0 disables",
        0.0,
        1.0,
    ),
    ParamSpec(
        "duration_factor", 1.1, "Abort if execution exceeds duration x factor + margin", 1.0, 10.0
    ),
    ParamSpec("duration_margin_s", 0.5, "Abort margin added to the scaled duration (s)", 0.0, 60.0),
    ParamSpec(
        "require_certificate",
        True,
        "Execute only a trajectory whose certificate (same stamp) is certified and names "
        "it by its digest",
    ),
    ParamSpec(
        "require_object_in_q0",
        True,
        "While a node publishes /object_in_q0 (apriltag_pose), start only on its latest "
        "verdict 'inside', given after the current certificate",
    ),
    ParamSpec(
        "object_verdict_max_age_s",
        10.0,
        "require_object_in_q0: refuse a verdict older than this (s); 0: any age",
        0.0,
        3600.0,
    ),
    ParamSpec(
        "hold_stream",
        True,
        "Keep streaming the held reference after the end/abort/cancel "
        "(EGM needs a continuous reference)",
    ),
    ParamSpec(
        "realtime_priority",
        50,
        "SCHED_FIFO priority of the stream thread (1-99; 0 = normal scheduling); like "
        "ros2_control's controller manager it is tried and a warning logged if not "
        "permitted",
        0,
        99,
        read_only=True,
    ),
    ParamSpec(
        "busy_wait_s",
        0.0002,
        "Busy-wait this long before each deadline (s) to cut jitter",
        0.0,
        0.004,
    ),
    # read-only: the status timer is made once, at start-up
    ParamSpec("status_rate_hz", 10.0, "Status publish rate (Hz)", 0.1, 100.0, read_only=True),
    ParamSpec(
        "robot_description",
        "",
        "URDF file with joint limits ('' = the shipped urdf/yumi.urdf)",
        read_only=True,
    ),
)

MOCK_HARDWARE = (
    ParamSpec(
        "mode",
        "mirror",
        "mirror (state = command), twin (mirror + the object's physics and a camera) or "
        "playback (bag)",
        read_only=True,
        constraints="one of: mirror, twin, playback",
    ),
    ParamSpec(
        "publish_rate_hz", 250.0, "Joint state publish rate (Hz)", 1.0, 1000.0, read_only=True
    ),
    ParamSpec(
        "joint_names",
        Unset("string_array"),
        "Joints of the mirrored robot (unset: adopt the names of the trajectory "
        "or of the first command)",
        read_only=True,
    ),
    ParamSpec(
        "initial_positions",
        Unset("double_array"),
        "Initial position per joint_names entry (rad)",
        read_only=True,
    ),
    ParamSpec(
        "initial_from_trajectory",
        True,
        "Seed unknown joints from the latched trajectory's first point",
    ),
    ParamSpec(
        "position_state_following_offset", 0.0, "Added to each mirrored command (rad)", -1.0, 1.0
    ),
    ParamSpec("disable_commands", False, "Stop following commands (emulates a lost connection)"),
    ParamSpec(
        "bag", "", "Playback: rosbag2 (MCAP) directory with recorded joint states", read_only=True
    ),
    ParamSpec(
        "bag_state_topic",
        "/joint_states",
        "Playback: topic of the recorded joint states",
        read_only=True,
    ),
    ParamSpec(
        "bag_command_topic",
        "/yumi/joint_command",
        "Playback: recorded command topic used for alignment",
        read_only=True,
    ),
    ParamSpec("divergence_rate_hz", 2.0, "Divergence report rate (Hz)", 0.1, 50.0, read_only=True),
    ParamSpec(
        "realtime_priority",
        40,
        "SCHED_FIFO priority of the publishing thread (0 = normal); a real controller's "
        "state stream is hard real-time, so the mock tries to be too; below the "
        "executor's 50 so that on one machine the command stream wins",
        0,
        99,
        read_only=True,
    ),
)

#: Declared by the mock hardware in mode `twin` only (nodes/mock_hardware_twin.py).
MOCK_HARDWARE_TWIN = (
    ParamSpec(
        "robot_config",
        "yumi",
        "twin: robot whose URDF and fingers move the object (config/<name>.yaml)",
        read_only=True,
    ),
    ParamSpec("object", "", "twin: object on the table ('' = the certificate's)", read_only=True),
    ParamSpec(
        "friction",
        0.0,
        "twin: finger-object friction coefficient (0 = the paper's frictionless model)",
        0.0,
        2.0,
        read_only=True,
    ),
    ParamSpec(
        "object_pose",
        [0.0, 0.0, 0.0],
        "twin: the object's first pose [x m, y m, theta rad], grasp frame",
        read_only=True,
    ),
    ParamSpec(
        "camera_rate_hz",
        2.0,
        "twin: camera frames per second while the joints rest (0 = no camera)",
        0.0,
        30.0,
        read_only=True,
    ),
)

#: Set by the mock hardware that starts the twin camera (no params file of its own).
TWIN_CAMERA = (
    ParamSpec("robot_config", "yumi", "robot whose grasp frame places the table", read_only=True),
    ParamSpec("rate_hz", 2.0, "frames per second while the arms rest", 0.1, 30.0, read_only=True),
)

#: Where the apriltag_pose node reads its perception config; declared first, since the
#: defaults of APRILTAG_POSE_DETECTION come from that file.
APRILTAG_POSE_SOURCES = (
    ParamSpec("config_file", "", "perception YAML (empty: the package's config/apriltag.yaml)"),
    ParamSpec(
        "robot_config",
        "",
        "robot config whose grasp_frame is the grasp plane (empty: "
        "config/yumi.yaml; 'none': the perception config's grasp_frame)",
    ),
)

#: apriltag_ros parameter names where there is one; FromConfig defaults come from the
#: perception config (`perception_defaults`).
APRILTAG_POSE_DETECTION = (
    ParamSpec("family", FromConfig("family"), "tag family, e.g. 36h11"),
    ParamSpec(
        "size", FromConfig("size"), "default tag edge (m): the OUTER BLACK square", 1e-3, 2.0
    ),
    ParamSpec("tag.ids", FromConfig("tag.ids"), "configured tag ids"),
    ParamSpec(
        "tag.frames", FromConfig("tag.frames"), "frame name per tag id (parallel to tag.ids)"
    ),
    ParamSpec("tag.sizes", FromConfig("tag.sizes"), "edge (m) per tag id (parallel to tag.ids)"),
    ParamSpec("max_hamming", FromConfig("max_hamming"), "bit errors corrected when decoding", 0, 5),
    ParamSpec(
        "refine", FromConfig("refine"), "corner refinement", constraints=" | ".join(REFINE_CHOICES)
    ),
    ParamSpec(
        "decimate",
        FromConfig("decimate"),
        "quad detection decimation (OpenCV apriltag refinement)",
        1.0,
        8.0,
    ),
    ParamSpec("blur", FromConfig("blur"), "Gaussian sigma (px) before quad detection", 0.0, 10.0),
    ParamSpec(
        "gamma",
        FromConfig("gamma"),
        "image intensity encoding the edge refinement decodes to linear "
        "light: 0 = estimated per tag from its black border (published as "
        "'gamma' on /object_placement); a number (2.2 sRGB-like, 1.0 "
        "linear) overrides it",
        0.0,
        5.0,
    ),
    ParamSpec("object", "", "object to locate (empty: whichever configured tag is in view)"),
    ParamSpec(
        "rectified",
        FromConfig("camera.rectified"),
        "images are rectified: use the projection matrix P",
    ),
    ParamSpec("base_frame", FromConfig("camera.base_frame"), "frame of /object_pose"),
    ParamSpec(
        "camera.xyz",
        FromConfig("camera.pose_in_base.xyz"),
        "camera optical frame position in the base frame (m)",
    ),
    ParamSpec(
        "camera.rpy",
        FromConfig("camera.pose_in_base.rpy"),
        "camera optical frame roll-pitch-yaw in the base frame (rad)",
    ),
    ParamSpec("plan_file", "", "plan JSON whose Q0 to use until a certificate is published"),
    ParamSpec(
        "sync_timeout", 2.0, "s without an image/camera_info pair before reporting", 0.1, 60.0
    ),
    ParamSpec(
        "image_qos",
        "sensor_data",
        "subscription QoS of image and camera_info: sensor_data (best "
        "effort, matches any publisher) or reliable (large frames between "
        "processes survive lost UDP fragments)",
        constraints="sensor_data | reliable",
    ),
    ParamSpec("publish_debug_image", False, "publish an annotated image on /apriltag/debug_image"),
)

APRILTAG_POSE = APRILTAG_POSE_SOURCES + APRILTAG_POSE_DETECTION


def perception_defaults(config) -> dict[str, object]:
    """The FromConfig defaults of APRILTAG_POSE_DETECTION from a loaded PerceptionConfig.

    ROS infers a parameter's type from its default, and an empty list has none: without
    configured tags the lists default to one entry (tag 0, no frame, the `size` declared
    before them). `tag.sizes` is therefore a function of the values declared so far.
    """
    from certgrasp_ros.rotations import rpy_from_rotation

    ids = sorted(config.tags.sizes)
    sizes = [config.tags.size_of(i) for i in ids]

    def tag_sizes(declared: Mapping[str, object]) -> list:
        return sizes or [declared["size"]]

    return {
        "family": config.detector.family,
        "size": config.tags.default_size,
        "tag.ids": ids or [0],
        "tag.frames": [config.tags.frame_of(i) for i in ids] or [""],
        "tag.sizes": tag_sizes,
        "max_hamming": config.detector.max_hamming,
        "refine": config.detector.refine,
        "decimate": config.detector.decimate,
        "blur": config.detector.blur,
        "gamma": float(config.detector.gamma or 0.0),
        "rectified": config.rectified,
        "base_frame": config.base_frame,
        "camera.xyz": [float(v) for v in config.base_T_camera[:3, 3]],
        "camera.rpy": [float(v) for v in rpy_from_rotation(config.base_T_camera[:3, :3])],
    }
