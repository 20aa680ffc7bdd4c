"""Record synthetic camera frames into an MCAP rosbag2 (image + camera_info, same stamps).

The shipped replay bag `test/data/bags/camera_poses/` is made by
`python -m certgrasp_ros.perception.camera_bag test/data/bags/camera_poses`; its ground
truth goes next to it as `camera_poses_truth.json`. The demo's recording of the square
(`test/data/bags/camera_square/`, one frame inside the default plan's certified Q0) is
`python -m certgrasp_ros.perception.camera_bag test/data/bags/camera_square --object square
--pose 0.002 -0.001 2`. Frames are mono8 (RealSense drivers
publish rgb8; mono8 keeps a 1280x720 frame at ~0.45 MB after zstd instead of ~1.6 MB, and
the node accepts both). No ROS needed: rosbags serialises the messages.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from certgrasp_ros.paths import config_path
from certgrasp_ros.perception.camera_info import CameraModel, load_camera_info
from certgrasp_ros.perception.pose import PerceptionConfig, load_perception_config
from certgrasp_ros.perception.synthetic_camera import PlacedTag, object_tag, render_tags

IMAGE_TOPIC = "/camera/camera/color/image_raw"
INFO_TOPIC = "/camera/camera/color/camera_info"
OPTICAL_FRAME = "camera_color_optical_frame"


@dataclass(frozen=True)
class Shot:
    """One recorded frame: which object tags lie where (planar poses in the grasp frame)."""

    label: str
    tags: tuple[tuple[int, tuple[float, float, float]], ...]  # (tag id, (x, y, θ))


# The shipped bag: inside the test Q0, outside it, no tag, and a tag of another object.
DEFAULT_SHOTS = (
    Shot("inside", ((0, (0.002, -0.001, math.radians(3.0))),)),
    Shot("outside", ((0, (0.016, 0.009, math.radians(-14.0))),)),
    Shot("empty", ()),
    Shot("other_object", ((1, (-0.03, 0.02, math.radians(40.0))),)),
)


def object_shots(
    object_name: str,
    poses: list[tuple[float, float, float]],
    config: PerceptionConfig | None = None,
) -> tuple[Shot, ...]:
    """One frame per planar pose (x, y m, θ rad in the grasp frame) of a configured object's
    tag: recordings of any object, e.g. the demo's square inside its plan's Q0."""
    config = config or load_perception_config(robot_config="none")
    tag_id = config.object_tag(object_name).tag_id  # unknown object: InputError
    return tuple(
        Shot(f"{object_name}_{k}", ((tag_id, (float(x), float(y), float(t))),))
        for k, (x, y, t) in enumerate(poses)
    )


def _qos_yaml() -> list[Qos]:
    """Offered QoS of the RealSense wrapper's image topics (its default: reliable, keep last 5).

    Reliable matters for replay between processes: a 0.9 MB frame is many UDP fragments, and
    with best effort one lost fragment loses the frame (usual with the default 212 KB
    socket buffer).
    """
    infinite = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)
    return [
        Qos(
            history=QosHistory.KEEP_LAST,
            depth=5,
            reliability=QosReliability.RELIABLE,
            durability=QosDurability.VOLATILE,
            deadline=infinite,
            lifespan=infinite,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=infinite,
            avoid_ros_namespace_conventions=False,
        )
    ]


def _shot_messages(
    store,
    shot: Shot,
    t_ns: int,
    camera: CameraModel,
    config: PerceptionConfig,
    by_tag: dict,
    rng: np.random.Generator,
):
    """One shot rendered as an Image (mono8) and its CameraInfo, both stamped t_ns."""
    Image = store.types["sensor_msgs/msg/Image"]
    CameraInfo = store.types["sensor_msgs/msg/CameraInfo"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    RegionOfInterest = store.types["sensor_msgs/msg/RegionOfInterest"]
    placed: list[PlacedTag] = []
    for tag_id, planar in shot.tags:
        spec = by_tag.get(tag_id)
        object_T_tag = spec.object_T_tag if spec else np.eye(4)
        placed.append(
            object_tag(
                tag_id, config.tags.size_of(tag_id), config.base_T_grasp, planar, object_T_tag
            )
        )
    frame = render_tags(camera, config.base_T_camera, placed, rng=rng)
    gray = cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY)
    header = Header(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id=OPTICAL_FRAME)
    image = Image(
        header=header,
        height=camera.height,
        width=camera.width,
        encoding="mono8",
        is_bigendian=0,
        step=camera.width,
        data=gray.reshape(-1),
    )
    info = CameraInfo(
        header=header,
        height=camera.height,
        width=camera.width,
        distortion_model=camera.distortion_model,
        d=camera.D.astype(np.float64),
        k=camera.K.reshape(-1),
        r=camera.R.reshape(-1),
        p=camera.P.reshape(-1),
        binning_x=0,
        binning_y=0,
        roi=RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )
    return image, info


def write_camera_bag(
    path: str | Path,
    shots: tuple[Shot, ...] = DEFAULT_SHOTS,
    *,
    camera: CameraModel | None = None,
    config: PerceptionConfig | None = None,
    period_s: float = 0.5,
    start_ns: int = 1_700_000_000_000_000_000,
    seed: int = 11,
) -> list[dict]:
    """Write the bag (refuses an existing path, like rosbag2); returns per-frame truth."""
    camera = camera or load_camera_info(config_path("camera_d415.yaml"))
    # The recording must not depend on the robot's current grasp-frame calibration.
    config = config or load_perception_config(robot_config="none")
    by_tag = {o.tag_id: o for o in config.objects.values()}
    store = get_typestore(Stores.ROS2_JAZZY)
    Image = store.types["sensor_msgs/msg/Image"]
    CameraInfo = store.types["sensor_msgs/msg/CameraInfo"]
    rng = np.random.default_rng(seed)
    truth = []
    writer = Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        image_conn = writer.add_connection(
            IMAGE_TOPIC,
            Image.__msgtype__,
            typestore=store,
            serialization_format="cdr",
            offered_qos_profiles=_qos_yaml(),
        )
        info_conn = writer.add_connection(
            INFO_TOPIC,
            CameraInfo.__msgtype__,
            typestore=store,
            serialization_format="cdr",
            offered_qos_profiles=_qos_yaml(),
        )
        for k, shot in enumerate(shots):
            t_ns = start_ns + int(round(k * period_s * 1e9))
            image, info = _shot_messages(store, shot, t_ns, camera, config, by_tag, rng)
            writer.write(image_conn, t_ns, store.serialize_cdr(image, Image.__msgtype__))
            writer.write(info_conn, t_ns, store.serialize_cdr(info, CameraInfo.__msgtype__))
            truth.append(
                {
                    "label": shot.label,
                    "stamp_ns": t_ns,
                    "base_T_grasp": config.base_T_grasp.tolist(),
                    "tags": [
                        {
                            "id": i,
                            "object": by_tag[i].object_name if i in by_tag else None,
                            "planar": list(p),
                        }
                        for i, p in shot.tags
                    ],
                }
            )
    return truth


def write_test_image(path: str | Path, shot: Shot, *, seed: int = 5) -> dict:
    """One synthetic frame as an image file (JPEG/PNG by suffix) and its truth."""
    camera = load_camera_info(config_path("camera_d415.yaml"))
    config = load_perception_config(robot_config="none")
    by_tag = {o.tag_id: o for o in config.objects.values()}
    placed = [
        object_tag(
            i,
            config.tags.size_of(i),
            config.base_T_grasp,
            p,
            by_tag[i].object_T_tag if i in by_tag else np.eye(4),
        )
        for i, p in shot.tags
    ]
    frame = render_tags(camera, config.base_T_camera, placed, rng=seed)
    if not cv2.imwrite(
        str(path), cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 92]
    ):
        raise OSError(f"cannot write {path}")
    return {
        "label": shot.label,
        "base_T_grasp": config.base_T_grasp.tolist(),
        "tags": [
            {
                "id": i,
                "planar": list(p),
                "camera_T_tag": frame.camera_T_tags[i].tolist(),
                "corners_px": frame.corners_px[i].tolist(),
            }
            for i, p in shot.tags
        ],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "path", help="bag directory to create (must not exist), or with --image an image file"
    )
    parser.add_argument(
        "--image", action="store_true", help="write one image of object T (tag 0) instead of a bag"
    )
    parser.add_argument(
        "--object",
        default=None,
        help="record this configured object (config/apriltag.yaml) at --pose "
        "instead of the shipped test shots",
    )
    parser.add_argument(
        "--pose",
        nargs=3,
        type=float,
        action="append",
        default=None,
        metavar=("X", "Y", "THETA_DEG"),
        help="planar pose in the grasp frame (m, m, deg), one frame each; "
        "repeatable (default: 0 0 0)",
    )
    args = parser.parse_args()
    if args.image:
        shot = Shot("T", ((0, (0.012, -0.018, math.radians(25.0))),))
        truth = write_test_image(args.path, shot)
        Path(args.path).with_suffix(".json").write_text(json.dumps(truth, indent=2) + "\n")
        print(f"wrote {args.path}")
        return
    shots = DEFAULT_SHOTS
    if args.object:
        poses = [(x, y, math.radians(t)) for x, y, t in (args.pose or [(0.0, 0.0, 0.0)])]
        shots = object_shots(args.object, poses)
    truth = write_camera_bag(args.path, shots)
    out = Path(args.path)
    (out.parent / f"{out.name}_truth.json").write_text(json.dumps(truth, indent=2) + "\n")
    size = sum(f.stat().st_size for f in out.iterdir())
    print(f"wrote {out} ({len(truth)} frames, {size / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
