"""Node `apriltag_pose`: finds the object's AprilTag and says whether it lies in Q0.

Subscribes (remappable, sensor-data QoS) `/camera/camera/color/image_raw` (sensor_msgs/Image)
and `/camera/camera/color/camera_info` (sensor_msgs/CameraInfo), paired by identical header
stamps as apriltag_ros does; when both arrive but never pair up it says so on
`/object_placement` instead of staying silent. The certified Q0 comes from the latched
`/certified_grasp/certificate` (or the `plan_file` parameter).

Publishes `/object_pose` (geometry_msgs/PoseStamped in the base frame), `/object_in_q0`
(std_msgs/Bool, once a Q0 is known; false when the object is not found), `/object_placement`
(diagnostic_msgs/DiagnosticArray: status, planar pose, advice sentence, the image's gamma)
and, with `publish_debug_image`, `/apriltag/debug_image`. All perception lives in
certgrasp_ros.perception; this file only converts messages.

Parameters: the tables `parameters.APRILTAG_POSE_SOURCES` and `APRILTAG_POSE_DETECTION`
(defaults partly from the perception config), documented in docs/perception.md.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import OrderedDict

import cv2
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Bool

from certgrasp_ros.errors import InputError, NotCertifiedError
from certgrasp_ros.nodes.node_support import LATCHED_QOS, declare_all, run_node
from certgrasp_ros.nodes.parameters import (
    APRILTAG_POSE_DETECTION,
    APRILTAG_POSE_SOURCES,
    perception_defaults,
)
from certgrasp_ros.perception.camera_info import CameraModel
from certgrasp_ros.perception.detection import (
    DetectorSettings,
    TagTable,
    quaternion_from_matrix,
)
from certgrasp_ros.perception.pipeline import ObjectPerception, PerceptionResult
from certgrasp_ros.perception.pose import PerceptionConfig, load_perception_config, transform
from certgrasp_ros.perception.q0_guidance import Q0Box, q0_of_plan_file
from certgrasp_ros.ros_messages import CERTIFICATE_STATUS_NAME, status_msg, status_values

STATUS_NAME = "certgrasp/object_placement"
RELIABLE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.RELIABLE
)
_CHANNELS = {"mono8": 1, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}


def image_to_gray(msg: Image) -> np.ndarray:
    """8-bit grey image from a sensor_msgs/Image (mono8, rgb8, bgr8, rgba8, bgra8)."""
    channels = _CHANNELS.get(msg.encoding)
    if channels is None:
        raise InputError(f"image encoding {msg.encoding!r} not supported ({', '.join(_CHANNELS)})")
    if msg.step < msg.width * channels or len(msg.data) < msg.height * msg.step:
        raise InputError(
            f"image {msg.width}x{msg.height} {msg.encoding}: step {msg.step} and "
            f"{len(msg.data)} data bytes do not hold the pixels"
        )
    row = np.frombuffer(msg.data, np.uint8)[: msg.height * msg.step].reshape(msg.height, msg.step)
    pixels = row[:, : msg.width * channels].reshape(msg.height, msg.width, channels)
    if channels == 1:
        return np.ascontiguousarray(pixels[:, :, 0])
    code = {
        "rgb8": cv2.COLOR_RGB2GRAY,
        "bgr8": cv2.COLOR_BGR2GRAY,
        "rgba8": cv2.COLOR_RGBA2GRAY,
        "bgra8": cv2.COLOR_BGRA2GRAY,
    }[msg.encoding]
    return cv2.cvtColor(pixels, code)


def _stamp_key(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


class AprilTagPoseNode(Node):
    def __init__(self) -> None:
        super().__init__("apriltag_pose")
        sources = declare_all(self, APRILTAG_POSE_SOURCES)
        config = load_perception_config(
            sources["config_file"] or None, robot_config=sources["robot_config"] or None
        )
        p = declare_all(self, APRILTAG_POSE_DETECTION, perception_defaults(config))
        if p["image_qos"] not in ("sensor_data", "reliable"):
            raise InputError(f"image_qos must be sensor_data or reliable, got {p['image_qos']!r}")
        self.rectified, self.sync_timeout = p["rectified"], p["sync_timeout"]
        self.debug_image = p["publish_debug_image"]
        size = p["size"]
        self.config = config = _with_parameters(config, p)
        self.object_name = p["object"] or None
        self._perception: ObjectPerception | None = None
        self._camera_key: tuple | None = None
        self.q0: Q0Box | None = None
        self.goal = (0.0, 0.0, 0.0)
        self.q0_note = "no certified plan yet (waiting for /certified_grasp/certificate)"
        if p["plan_file"]:
            self._load_plan(p["plan_file"])
        if self.object_name is not None:
            self.config.object_tag(self.object_name)  # unknown object: a startup error

        self._lock = threading.Lock()
        self._images: OrderedDict[int, Image] = OrderedDict()
        self._infos: OrderedDict[int, CameraInfo] = OrderedDict()
        self._last_image = self._last_info = self._last_pair = None  # monotonic s
        self._first_both: float | None = None
        self._first_image: float | None = None
        self.pairs = 0

        work = MutuallyExclusiveCallbackGroup()  # detection: one frame at a time
        misc = MutuallyExclusiveCallbackGroup()
        qos = qos_profile_sensor_data if p["image_qos"] == "sensor_data" else RELIABLE_QOS
        self.create_subscription(
            Image, "/camera/camera/color/image_raw", self._on_image, qos, callback_group=work
        )
        self.create_subscription(
            CameraInfo, "/camera/camera/color/camera_info", self._on_info, qos, callback_group=work
        )
        self.create_subscription(
            DiagnosticArray,
            "/certified_grasp/certificate",
            self._on_certificate,
            LATCHED_QOS,
            callback_group=misc,
        )
        self.pose_pub = self.create_publisher(PoseStamped, "/object_pose", 10)
        self.in_q0_pub = self.create_publisher(Bool, "/object_in_q0", 10)
        self.placement_pub = self.create_publisher(DiagnosticArray, "/object_placement", 10)
        self.debug_pub = (
            self.create_publisher(Image, "/apriltag/debug_image", 1) if self.debug_image else None
        )
        self.create_timer(0.5, self._check_sync, callback_group=misc)
        self.get_logger().info(
            f"apriltag_pose: tag{config.tags.family}, size {size} m, "
            f"{len(config.tags.sizes)} tags, object {self.object_name or '(any configured)'}, "
            f"grasp frame from {config.grasp_frame_source}"
        )

    # --- inputs ---------------------------------------------------------------------

    def _load_plan(self, path: str) -> None:
        """Q0 of a plan file, re-verified (`q0_of_plan_file`); a startup error otherwise."""
        try:
            self.q0, self.goal, _ = q0_of_plan_file(path, self.object_name)
        except NotCertifiedError as exc:
            raise InputError(f"plan_file {path}: {exc}") from None
        self.q0_note = f"Q0 from {path} (re-verified)"

    def _on_certificate(self, msg: DiagnosticArray) -> None:
        values = status_values(msg, CERTIFICATE_STATUS_NAME)
        if not values:
            return
        try:
            q0 = Q0Box.from_key_values(values)
        except (InputError, NotCertifiedError) as exc:
            self.q0, self.q0_note = None, str(exc)
            self.get_logger().warning(f"certificate without a usable Q0: {exc}")
            return
        try:
            goal = tuple(float(v) for v in json.loads(values.get("goal", "[0, 0, 0]")))
            if len(goal) != 3:
                raise ValueError
        except (ValueError, TypeError):
            self.get_logger().warning(f"certificate goal {values.get('goal')!r} is not [x, y, θ]")
            self.q0, self.q0_note = None, "certificate goal is not [x, y, theta]"
            return
        self.goal = goal
        self.q0, self.q0_note = q0, "Q0 from /certified_grasp/certificate"
        self.get_logger().info(f"Q0: {q0.describe()}")

    def _on_image(self, msg: Image) -> None:
        key = _stamp_key(msg.header)
        with self._lock:
            self._last_image = time.monotonic()
            if self._first_image is None:
                self._first_image = self._last_image
            info = self._infos.pop(key, None)
            if info is None:
                self._images[key] = msg
                while len(self._images) > 5:
                    self._images.popitem(last=False)
                return
        self._process(msg, info)

    def _on_info(self, msg: CameraInfo) -> None:
        key = _stamp_key(msg.header)
        with self._lock:
            self._last_info = time.monotonic()
            image = self._images.pop(key, None)
            if image is None:
                self._infos[key] = msg
                while len(self._infos) > 30:
                    self._infos.popitem(last=False)
                return
        self._process(image, msg)

    def _check_sync(self) -> None:
        """apriltag_ros's silent failure, made loud: both streams flow but never pair (or
        images flow and camera_info never comes)."""
        now = time.monotonic()
        with self._lock:
            no_info = (
                self._last_info is None
                and self._first_image is not None
                and now - self._first_image > self.sync_timeout
                and now - self._last_image < self.sync_timeout
            )
            have_both = self._last_image is not None and self._last_info is not None
            if have_both and self._first_both is None:
                self._first_both = now
            recent_pair = self._last_pair is not None and now - self._last_pair < self.sync_timeout
            waiting = (
                have_both
                and not recent_pair
                and now - max(self._first_both, self._last_pair or 0.0) > self.sync_timeout
                and now - min(self._last_image, self._last_info) < self.sync_timeout
            )
            img_stamp = next(reversed(self._images), None)
            info_stamp = next(reversed(self._infos), None)
        if no_info:
            text = (
                f"images arrive but no camera_info for {self.sync_timeout:.1f} s: is "
                f"{self.resolve_topic_name('/camera/camera/color/camera_info')} remapped?"
            )
            self.get_logger().warning(text, throttle_duration_sec=5.0)
            self._publish_status(
                DiagnosticStatus.ERROR,
                text,
                {"status": "no_camera_info"},
                self.get_clock().now().to_msg(),
            )
        elif waiting:
            text = (
                "image and camera_info are not synchronised: no identical stamps for "
                f"{self.sync_timeout:.1f} s (latest image {_fmt_stamp(img_stamp)}, "
                f"camera_info {_fmt_stamp(info_stamp)})"
            )
            self.get_logger().warning(text, throttle_duration_sec=5.0)
            self._publish_status(
                DiagnosticStatus.ERROR,
                text,
                {"status": "not_synchronised"},
                self.get_clock().now().to_msg(),
            )

    # --- processing -----------------------------------------------------------------

    def _camera(self, info: CameraInfo) -> CameraModel:
        key = (
            info.width,
            info.height,
            tuple(info.k),
            tuple(info.d),
            tuple(info.p),
            info.distortion_model,
        )
        if key != self._camera_key:
            camera = CameraModel.from_message_fields(
                width=info.width,
                height=info.height,
                k=info.k,
                d=info.d,
                r=info.r,
                p=info.p,
                distortion_model=info.distortion_model or "plumb_bob",
                name=info.header.frame_id or "camera",
            )
            self._perception = ObjectPerception(
                self.config, camera, object_name=self.object_name, rectified=self.rectified
            )
            self._camera_key = key
        return self._perception.camera

    def _process(self, image: Image, info: CameraInfo) -> None:
        with self._lock:
            self._last_pair = time.monotonic()
            self.pairs += 1
        stamp = image.header.stamp
        try:
            self._camera(info)
            gray = image_to_gray(image)
            result = self._perception.process(gray, q0=self.q0, goal=self.goal)
        except InputError as exc:
            self.get_logger().error(str(exc), throttle_duration_sec=5.0)
            self._publish_status(DiagnosticStatus.ERROR, str(exc), {"status": "bad_input"}, stamp)
            return
        self._publish_result(result, stamp)
        if self.debug_pub is not None:
            self.debug_pub.publish(_debug_image(gray, result, image.header))

    def _publish_result(self, result: PerceptionResult, stamp) -> None:
        loc = result.location
        values: dict[str, object] = {
            "status": loc.status,
            "object": loc.object_name,
            "tag_id": loc.tag_id,
            "seen_ids": list(loc.seen_ids),
            "q0": self.q0.describe() if self.q0 else "",
        }
        if loc.found:
            pose = PoseStamped()
            pose.header.stamp = stamp
            pose.header.frame_id = self.config.base_frame
            p = loc.base_T_object[:3, 3]
            q = quaternion_from_matrix(loc.base_T_object[:3, :3])
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in p)
            (
                pose.pose.orientation.x,
                pose.pose.orientation.y,
                pose.pose.orientation.z,
                pose.pose.orientation.w,
            ) = (float(v) for v in q)
            self.pose_pub.publish(pose)
            x, y, th = loc.planar
            values.update(
                {
                    "x": x,
                    "y": y,
                    "theta_deg": math.degrees(th),
                    "height_m": loc.height_m,
                    "tilt_deg": math.degrees(loc.tilt_rad),
                    "reprojection_error_px": loc.reprojection_error_px,
                    "tag_size_px": loc.tag_size_px,
                }
            )
        if result.gamma is not None:
            values["gamma"] = result.gamma
            values["gamma_source"] = "estimated" if result.gamma_estimated else "configured"
        if self.q0 is not None:
            inside = bool(result.advice is not None and result.advice.inside)
            self.in_q0_pub.publish(Bool(data=inside))
            values["in_q0"] = inside
        if result.advice is not None:
            advice = result.advice.to_dict()
            values.update(
                {
                    k: advice[k]
                    for k in ("move_forward_mm", "move_left_mm", "rotate_ccw_deg", "sentence")
                }
            )
            level = DiagnosticStatus.OK if result.advice.inside else DiagnosticStatus.WARN
            message = result.advice.sentence
        elif loc.found:
            level, message = DiagnosticStatus.WARN, f"{loc.message}; {self.q0_note}"
        else:
            level, message = DiagnosticStatus.ERROR, loc.message
        self._publish_status(level, message, values, stamp)

    def _publish_status(self, level: bytes, message: str, values: dict, stamp) -> None:
        self.placement_pub.publish(
            status_msg(STATUS_NAME, level, message, values, stamp, hardware_id="camera")
        )


def _with_parameters(config: PerceptionConfig, p: dict) -> PerceptionConfig:
    """The loaded perception config with the declared parameters (which default to it)
    in place of its detector, tag table, camera pose and base frame."""
    family, size, gamma = p["family"], p["size"], p["gamma"]
    camera_xyz, camera_rpy, tag_frames = p["camera.xyz"], p["camera.rpy"], p["tag.frames"]
    config.detector = DetectorSettings(
        family=family,
        max_hamming=p["max_hamming"],
        refine=p["refine"],
        decimate=p["decimate"],
        blur=p["blur"],
        gamma=gamma if gamma > 0.0 else None,
    )
    config.tags = TagTable.from_lists(
        default_size=size,
        ids=list(p["tag.ids"]),
        frames=[f for f in tag_frames if f] if any(tag_frames) else [],
        sizes=list(p["tag.sizes"]),
        family=family,
    )
    if len(camera_xyz) != 3 or len(camera_rpy) != 3:
        raise InputError("camera.xyz and camera.rpy need 3 values each")
    config.base_T_camera = transform(camera_xyz, camera_rpy)
    config.base_frame = p["base_frame"]
    return config


def _fmt_stamp(key: int | None) -> str:
    return "none" if key is None else f"{key // 1_000_000_000}.{key % 1_000_000_000:09d}"


def _debug_image(gray: np.ndarray, result: PerceptionResult, header) -> Image:
    canvas = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    for tag in result.tags:
        pts = np.round(tag.corners).astype(np.int32)
        cv2.polylines(canvas, [pts], True, (0, 255, 0) if tag.configured else (0, 0, 255), 2)
        cv2.circle(canvas, tuple(pts[0]), 4, (255, 0, 0), -1)  # first corner (top-left)
        cv2.putText(
            canvas,
            str(tag.id),
            tuple(pts.mean(axis=0).astype(int)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.7,
            (0, 255, 255),
            2,
        )
    text = result.advice.sentence if result.advice else result.location.message
    cv2.putText(canvas, text[:110], (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 255, 255), 2)
    msg = Image()
    msg.header = header
    msg.height, msg.width = canvas.shape[:2]
    msg.encoding = "bgr8"
    msg.step = msg.width * 3
    msg.data = canvas.tobytes()
    return msg


def main(args: list[str] | None = None) -> int:
    return run_node(AprilTagPoseNode, args, threads=2)


if __name__ == "__main__":
    raise SystemExit(main())
