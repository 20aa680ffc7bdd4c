"""The twin's colour camera `certgrasp_twin_camera`, started by the mock hardware in twin mode.

Renders the configured tag of the twin's object (`/mock_hardware/twin` names it) at its true
pose (`/mock_hardware/object_pose`) with the perception package's synthetic D415 (lens
distortion, blur, noise, gamma-encoded like a colour camera) and publishes
`/camera/camera/color/image_raw` (rgb8) + `camera_info` with the stamp of the pose it shows,
so a verdict on a frame can be told apart from one on the previous placement. No frames
while a stream moves the arms (`streaming` in the twin's status): a real camera's view of
the tag is blocked then, and a render would compete with the stream for the CPU.
"""

from __future__ import annotations

import functools
import os

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest

from certgrasp_ros.nodes.node_support import declare_all, run_node
from certgrasp_ros.nodes.parameters import TWIN_CAMERA
from certgrasp_ros.ros_messages import status_values

# the RealSense wrapper's image QoS: reliable, keep last 5 (with best effort, one lost
# fragment of a 2.7 MB frame loses the frame)
IMAGE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.RELIABLE
)
TWIN_STATUS_NAME = "certgrasp/mock_hardware/twin"


@functools.lru_cache(maxsize=2)
def camera_setup(robot_config: str):
    """(perception config, camera model) of the shipped camera, grasp frame from the robot."""
    from certgrasp_ros.paths import config_path
    from certgrasp_ros.perception.camera_info import load_camera_info
    from certgrasp_ros.perception.pose import load_perception_config

    perception = load_perception_config(robot_config=config_path(f"{robot_config}.yaml"))
    camera = load_camera_info(config_path(perception.camera_info_file or "camera_d415.yaml"))
    return perception, camera


def camera_msgs(rgb: np.ndarray, camera, stamp, frame_id: str) -> tuple[Image, CameraInfo]:
    """One colour frame and its camera_info, stamped alike (what image_proc pairs)."""
    image = Image(
        height=rgb.shape[0],
        width=rgb.shape[1],
        encoding="rgb8",
        is_bigendian=0,
        step=rgb.shape[1] * 3,
        data=np.ascontiguousarray(rgb).tobytes(),
    )
    info = CameraInfo(
        height=camera.height,
        width=camera.width,
        distortion_model=camera.distortion_model,
        d=[float(v) for v in np.ravel(camera.D)],
        k=[float(v) for v in np.ravel(camera.K)],
        r=[float(v) for v in np.ravel(camera.R)],
        p=[float(v) for v in np.ravel(camera.P)],
        roi=RegionOfInterest(),
    )
    for msg in (image, info):
        msg.header.stamp, msg.header.frame_id = stamp, frame_id
    return image, info


class TwinCameraNode(Node):
    def __init__(self) -> None:
        super().__init__("certgrasp_twin_camera")
        values = declare_all(self, TWIN_CAMERA)
        robot_config, rate = values["robot_config"], values["rate_hz"]
        self.perception, self.camera = camera_setup(robot_config)
        self.object_name = ""
        self.streaming = False
        self.pose: PoseStamped | None = None
        self.frames = 0
        self.create_subscription(DiagnosticArray, "/mock_hardware/twin", self._on_status, 10)
        self.create_subscription(PoseStamped, "/mock_hardware/object_pose", self._on_pose, 10)
        self.image_pub = self.create_publisher(Image, "/camera/camera/color/image_raw", IMAGE_QOS)
        self.info_pub = self.create_publisher(
            CameraInfo, "/camera/camera/color/camera_info", IMAGE_QOS
        )
        self.create_timer(1.0 / rate, self._frame)
        self._parent = os.getppid()
        self.create_timer(0.5, self._check_parent)

    def _check_parent(self) -> None:
        """The mock hardware started this camera: when it is gone (even killed), so is it."""
        if os.getppid() != self._parent:
            raise KeyboardInterrupt

    def _on_status(self, msg: DiagnosticArray) -> None:
        values = status_values(msg, TWIN_STATUS_NAME)
        self.object_name = values.get("object", "")
        self.streaming = values.get("streaming") == "true"

    def _on_pose(self, msg: PoseStamped) -> None:
        self.pose = msg

    def _frame(self) -> None:
        from certgrasp_ros.nodes.mock_hardware_twin import yaw_of
        from certgrasp_ros.perception.synthetic_camera import render_object_frame

        pose = self.pose
        if pose is None or not self.object_name or self.streaming:
            return
        planar = (pose.pose.position.x, pose.pose.position.y, yaw_of(pose.pose.orientation))
        frame = render_object_frame(
            self.object_name, planar, config=self.perception, camera=self.camera, rng=self.frames
        )
        image, info = camera_msgs(
            frame.image, self.camera, pose.header.stamp, self.perception.camera_frame
        )
        self.image_pub.publish(image)
        self.info_pub.publish(info)
        self.frames += 1


def main(args: list[str] | None = None) -> int:
    return run_node(TwinCameraNode, args, name="certgrasp_twin_camera")


if __name__ == "__main__":
    raise SystemExit(main())
