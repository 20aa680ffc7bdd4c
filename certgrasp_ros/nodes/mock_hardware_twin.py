"""The ROS side of the mock hardware's `twin` mode (the physics is `mock_hardware.twin`).

Inputs: the latched certificate (which object to simulate, unless `object` is set), the
latched trajectory (its first point is where `/mock_hardware/reset` puts the joints) and
`/mock_hardware/set_object_pose` (geometry_msgs/PoseStamped in the grasp frame; refused while
a stream moves the joints). Outputs: `/mock_hardware/object_pose` (PoseStamped, grasp frame
`certgrasp_grasp`), a colour camera (`/camera/camera/color/image_raw` rgb8, gamma-encoded,
+ `camera_info`, same stamps) rendered from the object's pose by the perception package's
synthetic camera, and `/mock_hardware/twin` (DiagnosticArray: object, pose, penetration,
last placement).

The camera renders only while no stream moves the joints (a real camera's view of the tag
is blocked by the arms during a grasp), and in a worker process of its own: a 0.2 s render
in this process would hold the GIL the 250 Hz state stream needs, and the executor's
watchdog would read the gaps as lost hardware.
"""

from __future__ import annotations

import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from certgrasp_ros.errors import InputError
from certgrasp_ros.mock_hardware import MirrorHardware, TwinHardware, TwinSettings
from certgrasp_ros.nodes.node_support import LATCHED_QOS, declare_all
from certgrasp_ros.nodes.parameters import MOCK_HARDWARE_TWIN
from certgrasp_ros.ros_messages import CERTIFICATE_STATUS_NAME, status_msg, status_values

GRASP_FRAME = "certgrasp_grasp"
TWIN_STATUS_NAME = "certgrasp/mock_hardware/twin"
POSE_EVERY_TICKS = 5  # /mock_hardware/object_pose at a fifth of the state rate


def yaw_of(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def planar_pose_msg(pose, stamp, frame_id: str = GRASP_FRAME) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.pose.position.x, msg.pose.position.y = float(pose[0]), float(pose[1])
    msg.pose.orientation.z = math.sin(float(pose[2]) / 2.0)
    msg.pose.orientation.w = math.cos(float(pose[2]) / 2.0)
    return msg


class TwinPart:
    """Parameters, topics and the camera thread of twin mode, owned by the mock node."""

    def __init__(self, node, mirror: MirrorHardware) -> None:
        self.node = node
        self.mirror = mirror
        values = declare_all(node, MOCK_HARDWARE_TWIN)
        self.robot_config, self.object_param = values["robot_config"], values["object"]
        self.friction, self.camera_rate = values["friction"], values["camera_rate_hz"]
        start = values["object_pose"]
        if len(start) != 3 or not all(math.isfinite(v) for v in start):
            raise InputError(f"object_pose must be three finite numbers, got {list(start)}")
        from certgrasp_ros.robot.model import RobotModel

        self.robot = RobotModel(self.robot_config)
        self.start_pose = [float(v) for v in start]
        self.twin: TwinHardware | None = None
        self.object_name = ""
        self.placement = "not placed yet"
        self.trajectory_start: tuple[list[str], list[float]] | None = None
        self._lock = threading.Lock()
        self._ticks = 0
        self._moving = False
        if self.object_param:
            self._build(self.object_param)
        node.create_subscription(
            DiagnosticArray, "/certified_grasp/certificate", self._on_certificate, LATCHED_QOS
        )
        node.create_subscription(
            JointTrajectoryMsg,
            "/certified_grasp/joint_trajectory",
            self._on_trajectory,
            LATCHED_QOS,
        )
        node.create_subscription(PoseStamped, "/mock_hardware/set_object_pose", self._on_place, 10)
        node.create_service(Trigger, "/mock_hardware/reset", self._on_reset)
        self.pose_pub = node.create_publisher(PoseStamped, "/mock_hardware/object_pose", 10)
        self.status_pub = node.create_publisher(DiagnosticArray, "/mock_hardware/twin", 10)
        node.create_timer(1.0, self.publish_status)
        self._camera = None
        if self.camera_rate > 0:
            self._setup_camera()

    # --- the object ---------------------------------------------------------------------
    def _build(self, name: str) -> None:
        from certgrasp_ros.geometry.objects import load_object

        obj = load_object(name)  # InputError: unknown object
        twin = TwinHardware(
            self.robot, obj.pieces, TwinSettings(friction=self.friction), self.mirror
        )
        twin.place(self.start_pose)
        with self._lock:
            self.twin, self.object_name = twin, name
            self.placement = f"placed at the start pose {self._pose_text(self.start_pose)}"
        self.node.get_logger().info(f"twin: {name} on the table, friction {self.friction:g}")

    def _on_certificate(self, msg: DiagnosticArray) -> None:
        name = status_values(msg, CERTIFICATE_STATUS_NAME).get("object", "")
        if self.object_param or not name or name == self.object_name:
            return
        try:
            self._build(name)
        except InputError as exc:
            self.node.get_logger().error(f"twin: cannot simulate object {name!r}: {exc}")

    def _on_trajectory(self, msg: JointTrajectoryMsg) -> None:
        if msg.points:
            self.trajectory_start = (list(msg.joint_names), list(msg.points[0].positions))

    @staticmethod
    def _pose_text(pose) -> str:
        return (
            f"x {pose[0] * 1e3:+.2f} mm, y {pose[1] * 1e3:+.2f} mm, "
            f"theta {math.degrees(pose[2]):+.2f} deg"
        )

    def _on_place(self, msg: PoseStamped) -> None:
        pose = (msg.pose.position.x, msg.pose.position.y, yaw_of(msg.pose.orientation))
        frame = msg.header.frame_id
        twin = self.twin
        if twin is None:
            result = "refused: no object yet (no certificate names one, parameter object unset)"
        elif frame not in ("", GRASP_FRAME):
            result = f"refused: pose in frame {frame!r}, expected {GRASP_FRAME!r}"
        elif twin.moving(time.monotonic()):
            result = "refused: a stream is moving the joints"
        else:
            try:
                twin.place(pose)
                result = f"placed at {self._pose_text(pose)}"
            except InputError as exc:
                result = f"refused: {exc}"
        with self._lock:
            self.placement = result
        log = self.node.get_logger()
        (log.info if result.startswith("placed") else log.warning)(f"twin: {result}")
        self.publish_status()

    def _on_reset(self, request, response):
        twin, start = self.twin, self.trajectory_start
        if start is None:
            response.success, response.message = False, "no trajectory received yet"
        elif twin is not None and twin.moving(time.monotonic()):
            response.success, response.message = False, "a stream is moving the joints"
        else:
            self.mirror.reset(*start)
            response.success = True
            response.message = f"{len(start[0])} joints at the trajectory's first point"
        return response

    # --- outputs ------------------------------------------------------------------------
    def tick(self, now: float, stamp) -> None:
        """One state period: integrate the physics, and now and then say where the object is."""
        twin = self.twin
        if twin is None:
            return
        twin.advance(now)
        self._ticks += 1
        if self._ticks % POSE_EVERY_TICKS == 0:
            moving = twin.moving(now)
            if moving != self._moving:  # the camera pauses while a stream moves the arms
                self._moving = moving
                self.publish_status()
            try:
                self.pose_pub.publish(planar_pose_msg(twin.object_pose(), stamp))
            except RuntimeError:  # the context is shutting down
                pass

    def publish_status(self) -> None:
        twin = self.twin
        values: dict[str, object] = {
            "object": self.object_name,
            "placement": self.placement,
            "friction": self.friction,
            "streaming": self._moving,
        }
        if twin is not None:
            x, y, th = twin.object_pose()
            values.update(
                {
                    "x": float(x),
                    "y": float(y),
                    "theta_deg": math.degrees(th),
                    "max_penetration_mm": twin.max_penetration * 1e3,
                }
            )
        level = DiagnosticStatus.OK if twin is not None else DiagnosticStatus.WARN
        message = self.placement if twin is not None else "waiting for an object"
        self.status_pub.publish(
            status_msg(
                TWIN_STATUS_NAME, level, message, values, self.node.get_clock().now().to_msg()
            )
        )

    # --- camera ---------------------------------------------------------------------
    def _setup_camera(self) -> None:
        """The camera is a node process of its own (twin_camera_node), so that neither its
        renders nor the transport of 2.7 MB frames hold this process's GIL, which the 250 Hz
        state stream needs (the executor's watchdog would read the gaps as lost hardware)."""
        import subprocess
        import sys

        args = [
            sys.executable,
            "-m",
            "certgrasp_ros.nodes.twin_camera_node",
            "--ros-args",
            "-p",
            f"robot_config:={self.robot_config}",
            "-p",
            f"rate_hz:={self.camera_rate!r}",
        ]
        self._camera = subprocess.Popen(args)

    def close(self) -> None:
        if self._camera is not None and self._camera.poll() is None:
            import signal
            import subprocess

            self._camera.send_signal(signal.SIGINT)
            try:
                self._camera.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self._camera.kill()
