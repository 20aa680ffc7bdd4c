"""The ROS side of the mock hardware's `twin` mode (the physics is `mock_hardware.twin`).

Inputs: the latched certificate (which object to simulate, unless `object` is set), the
latched trajectory (its first point is where `/mock_hardware/reset` puts the joints) and
`/mock_hardware/set_object_pose` (geometry_msgs/PoseStamped in the grasp frame; refused while
a stream moves the joints). Outputs: `/mock_hardware/object_pose` (PoseStamped, grasp frame
`certgrasp_grasp`), a colour camera (`/camera/camera/color/image_raw` rgb8, gamma-encoded,
+ `camera_info`, same stamps) rendered from the object's pose by the perception package's
synthetic camera, and `/mock_hardware/twin` (DiagnosticArray: object, pose, penetration,
last placement).

The camera renders only while no stream moves the joints: a real camera's view of the tag
is blocked by the arms during a grasp, and a 0.2 s render must not compete with the 250 Hz
state stream for the CPU.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from certgrasp_ros.errors import InputError
from certgrasp_ros.mock_hardware import MirrorHardware, TwinHardware, TwinSettings
from certgrasp_ros.nodes.node_support import LATCHED_QOS, declare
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


def camera_msgs(rgb: np.ndarray, camera, stamp, frame_id: str) -> tuple[Image, CameraInfo]:
    """One colour frame and its camera_info, stamped alike (what image_proc pairs)."""
    image = Image(height=rgb.shape[0], width=rgb.shape[1], encoding="rgb8", is_bigendian=0,
                  step=rgb.shape[1] * 3, data=np.ascontiguousarray(rgb).tobytes())
    info = CameraInfo(height=camera.height, width=camera.width,
                      distortion_model=camera.distortion_model,
                      d=[float(v) for v in np.ravel(camera.D)],
                      k=[float(v) for v in np.ravel(camera.K)],
                      r=[float(v) for v in np.ravel(camera.R)],
                      p=[float(v) for v in np.ravel(camera.P)],
                      roi=RegionOfInterest())
    for msg in (image, info):
        msg.header.stamp, msg.header.frame_id = stamp, frame_id
    return image, info


class TwinPart:
    """Parameters, topics and the camera thread of twin mode, owned by the mock node."""

    def __init__(self, node, mirror: MirrorHardware) -> None:
        self.node = node
        self.mirror = mirror
        self.robot_config = declare(node, "robot_config", "yumi",
                                    "twin: robot whose URDF and fingers move the object "
                                    "(config/<name>.yaml)", read_only=True)
        self.object_param = declare(node, "object", "",
                                    "twin: object on the table ('' = the certificate's)",
                                    read_only=True)
        self.friction = declare(node, "friction", 0.0,
                                "twin: finger-object friction coefficient (0 = the paper's "
                                "frictionless model)", low=0.0, high=2.0, read_only=True)
        start = declare(node, "object_pose", [0.0, 0.0, 0.0],
                        "twin: the object's first pose [x m, y m, theta rad], grasp frame",
                        read_only=True)
        self.camera_rate = declare(node, "camera_rate_hz", 2.0,
                                   "twin: camera frames per second while the joints rest "
                                   "(0 = no camera)", low=0.0, high=30.0, read_only=True)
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
        self._frames = 0
        if self.object_param:
            self._build(self.object_param)
        node.create_subscription(DiagnosticArray, "/certified_grasp/certificate",
                                 self._on_certificate, LATCHED_QOS)
        node.create_subscription(JointTrajectoryMsg, "/certified_grasp/joint_trajectory",
                                 self._on_trajectory, LATCHED_QOS)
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
        twin = TwinHardware(self.robot, obj.pieces, TwinSettings(friction=self.friction),
                            self.mirror)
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
        return (f"x {pose[0] * 1e3:+.2f} mm, y {pose[1] * 1e3:+.2f} mm, "
                f"theta {math.degrees(pose[2]):+.2f} deg")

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
            try:
                self.pose_pub.publish(planar_pose_msg(twin.object_pose(), stamp))
            except RuntimeError:  # the context is shutting down
                pass

    def publish_status(self) -> None:
        twin = self.twin
        values: dict[str, object] = {"object": self.object_name, "placement": self.placement,
                                     "friction": self.friction, "camera_frames": self._frames}
        if twin is not None:
            x, y, th = twin.object_pose()
            values.update({"x": float(x), "y": float(y), "theta_deg": math.degrees(th),
                           "max_penetration_mm": twin.max_penetration * 1e3})
        level = DiagnosticStatus.OK if twin is not None else DiagnosticStatus.WARN
        message = self.placement if twin is not None else "waiting for an object"
        self.status_pub.publish(status_msg(TWIN_STATUS_NAME, level, message, values,
                                           self.node.get_clock().now().to_msg()))

    # --- camera -------------------------------------------------------------------------
    def _setup_camera(self) -> None:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from certgrasp_ros.paths import config_path
        from certgrasp_ros.perception.camera_info import load_camera_info
        from certgrasp_ros.perception.pose import load_perception_config

        # the RealSense wrapper's image QoS: reliable, keep last 5 (a lost fragment of a
        # best-effort 2.7 MB frame loses the frame)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.perception = load_perception_config(
            robot_config=config_path(f"{self.robot_config}.yaml"))
        self.camera = load_camera_info(
            config_path(self.perception.camera_info_file or "camera_d415.yaml"))
        self.image_pub = self.node.create_publisher(
            Image, "/camera/camera/color/image_raw", qos)
        self.info_pub = self.node.create_publisher(
            CameraInfo, "/camera/camera/color/camera_info", qos)
        self._stop = threading.Event()
        self._camera = threading.Thread(target=self._camera_loop, daemon=True,
                                        name="twin_camera")
        self._camera.start()

    def _camera_loop(self) -> None:
        from certgrasp_ros.perception.synthetic_camera import render_object_frame

        period = 1.0 / self.camera_rate
        next_frame = time.monotonic()
        while not self._stop.wait(max(0.0, next_frame - time.monotonic())):
            next_frame += period
            twin = self.twin
            if twin is None or twin.moving(time.monotonic()):
                continue
            pose = tuple(float(v) for v in twin.object_pose())
            frame = render_object_frame(self.object_name, pose, config=self.perception,
                                        camera=self.camera, rng=self._frames)
            stamp = self.node.get_clock().now().to_msg()
            image, info = camera_msgs(frame.image, self.camera, stamp,
                                      self.perception.camera_frame)
            try:
                self.image_pub.publish(image)
                self.info_pub.publish(info)
            except RuntimeError:
                return
            self._frames += 1

    def close(self) -> None:
        if self._camera is not None:
            self._stop.set()
            self._camera.join(timeout=2.0)
