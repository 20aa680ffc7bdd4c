"""The apriltag_pose node on a real ROS graph: bag replay, unsynchronised inputs, bad params."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import wait_for

BAG = Path(__file__).parent / "data" / "bags" / "camera_poses"
PLANS = Path(__file__).parent / "data" / "plans"
TRUTH = json.loads((BAG.parent / "camera_poses_truth.json").read_text())
Q0_BOX = {"x": [-0.005, 0.005], "y": [-0.004, 0.004], "theta_deg": [-8.0, 8.0]}


def _values(array) -> dict:
    return {kv.key: kv.value for kv in array.status[0].values}


def _stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


@pytest.fixture
def certificate(probe):
    """A certified plan's certificate on the latched topic (kept alive by the publisher)."""
    from diagnostic_msgs.msg import DiagnosticArray

    from certgrasp_ros.nodes.node_support import LATCHED_QOS
    from certgrasp_ros.ros_messages import certificate_msg

    pub = probe.node.create_publisher(DiagnosticArray, "/certified_grasp/certificate", LATCHED_QOS)
    cert = {"certified": True, "reasons": [], "q0": {"inner_box": Q0_BOX}}
    pub.publish(certificate_msg({"certificate": cert}, probe.node.get_clock().now().to_msg()))
    return pub


@pytest.mark.ros
def test_bag_replay_publishes_pose_q0_and_advice(probe, node_procs, certificate):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import Image
    from std_msgs.msg import Bool

    from certgrasp_ros.bags.player import BagPlayer
    from certgrasp_ros.perception.pose import invert, load_perception_config, planar_pose

    for msg_type, topic in (
        (PoseStamped, "/object_pose"),
        (Bool, "/object_in_q0"),
        (DiagnosticArray, "/object_placement"),
        (Image, "/apriltag/debug_image"),
    ):
        probe.subscribe(msg_type, topic)
    node = node_procs(
        "apriltag_pose_node",
        {
            "object": "T",
            "image_qos": "reliable",
            "publish_debug_image": True,
            "robot_config": "none",
        },
    )
    player = BagPlayer(probe.node, BAG)
    wait_for(
        lambda: (
            not node.alive()
            or (
                all(p.get_subscription_count() > 0 for p in player.publishers.values())
                and certificate.get_subscription_count() > 0
            )
        ),
        60,
        "apriltag_pose subscriptions",
    )
    assert node.alive(), node.output()
    time.sleep(0.5)  # the latched certificate reaches the node
    stamps = {t["stamp_ns"]: t for t in TRUTH}

    def seen():
        return {_stamp_ns(m.header) for m in probe.received("/object_placement")} & set(stamps)

    player.play()
    wait_for(lambda: len(seen()) == len(stamps) or not node.alive(), 30, "a placement per frame")
    assert node.alive(), node.output()
    assert len(seen()) == len(stamps), node.output()

    by_label = {}
    for msg in probe.received("/object_placement"):
        key = _stamp_ns(msg.header)
        if key in stamps:
            by_label[stamps[key]["label"]] = (msg.status[0], _values(msg))
    status, values = by_label["inside"]
    assert values["status"] == "ok" and values["in_q0"] == "true", status.message
    assert status.message.startswith("The object is inside Q0")
    # the recording is gamma-encoded (2.2) and the node is given no gamma: it finds it
    assert values["gamma_source"] == "estimated"
    assert float(values["gamma"]) == pytest.approx(2.2, abs=0.15)
    status, values = by_label["outside"]
    assert values["in_q0"] == "false"
    assert "Move the object" in status.message and "towards the robot" in status.message
    assert "rotate it" in status.message and "counter-clockwise" in status.message
    assert by_label["empty"][1]["status"] == "no_tag"
    assert by_label["other_object"][1]["status"] == "wrong_tag"
    assert "T_tag" in by_label["other_object"][0].message

    # /object_pose: base frame, at the recorded stamp, where the object really was
    config = load_perception_config(robot_config="none")  # as when the bag was recorded
    np.testing.assert_allclose(config.base_T_grasp, TRUTH[0]["base_T_grasp"])
    poses = {_stamp_ns(m.header): m for m in probe.received("/object_pose")}
    inside = next(t for t in TRUTH if t["label"] == "inside")
    pose = poses[inside["stamp_ns"]]
    assert pose.header.frame_id == "yumi_base_link"
    q = pose.pose.orientation
    x, y, z, w = q.x, q.y, q.z, q.w
    base_T_object = np.eye(4)
    base_T_object[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    base_T_object[:3, 3] = [pose.pose.position.x, pose.pose.position.y, pose.pose.position.z]
    px, py, pth = planar_pose(invert(config.base_T_grasp) @ base_T_object)
    tx, ty, tth = inside["tags"][0]["planar"]
    assert math.hypot(px - tx, py - ty) < 1e-3
    assert abs(math.degrees(pth - tth)) < 0.3
    assert {_stamp_ns(m.header) for m in probe.received("/object_pose")} <= set(stamps)
    assert [m.data for m in probe.received("/object_in_q0")].count(True) >= 1
    debug = probe.received("/apriltag/debug_image")
    assert debug and (debug[0].width, debug[0].height, debug[0].encoding) == (1280, 720, "bgr8")


@pytest.mark.ros
@pytest.mark.parametrize(
    "send_info, status, words",
    [
        (True, "not_synchronised", "image and camera_info are not synchronised"),
        (False, "no_camera_info", "images arrive but no camera_info"),
    ],
)
def test_unpaired_inputs_are_reported(probe, node_procs, send_info, status, words):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import CameraInfo, Image

    probe.subscribe(DiagnosticArray, "/object_placement")
    node = node_procs("apriltag_pose_node", {"sync_timeout": 0.5})
    img_pub = probe.node.create_publisher(
        Image, "/camera/camera/color/image_raw", qos_profile_sensor_data
    )
    info_pub = probe.node.create_publisher(
        CameraInfo, "/camera/camera/color/camera_info", qos_profile_sensor_data
    )
    wait_for(
        lambda: (
            not node.alive()
            or (img_pub.get_subscription_count() and info_pub.get_subscription_count())
        ),
        60,
        "apriltag_pose subscriptions",
    )
    assert node.alive(), node.output()

    def complaint():
        for msg in probe.received("/object_placement"):
            if words in msg.status[0].message:
                return msg
        return None

    deadline = time.monotonic() + 20
    k = 0
    while complaint() is None and time.monotonic() < deadline:
        k += 1
        image = Image(height=8, width=8, encoding="mono8", step=8, data=bytes(64))
        image.header.stamp.sec, image.header.stamp.nanosec = 100 + k, 0
        img_pub.publish(image)
        if send_info:
            info = CameraInfo(height=8, width=8, k=[500.0, 0, 4, 0, 500.0, 4, 0, 0, 1])
            info.header.stamp.sec, info.header.stamp.nanosec = 100 + k, 5_000_000  # 5 ms apart
            info_pub.publish(info)
        time.sleep(0.1)
    msg = complaint()
    assert msg is not None, node.output()
    assert msg.status[0].level == msg.status[0].ERROR
    assert _values(msg)["status"] == status


@pytest.mark.parametrize(
    "params, words",
    [
        (
            {"tag.ids": [0, 1], "tag.sizes": [0.04], "tag.frames": ["a", "b"]},
            "tag.sizes has 1 entries but tag.ids has 2",
        ),
        ({"object": "banana"}, "object 'banana' has no tag"),
        ({"plan_file": "UNCERTIFIED"}, "is not certified"),
    ],
)
@pytest.mark.ros
def test_bad_parameters_stop_the_node_with_one_line(node_procs, tmp_path, params, words):
    if params.get("plan_file") == "UNCERTIFIED":  # a stored "certified" is not trusted
        plan = json.loads((PLANS / "square_pinwheel_far.json").read_text())
        plan["certificate"] = {
            "certified": True,
            "q0": {"inner_box": {"x": [-0.01, 0.01], "y": [-0.01, 0.01], "theta_deg": [-10, 10]}},
        }
        (tmp_path / "plan.json").write_text(json.dumps(plan))
        params = {"plan_file": str(tmp_path / "plan.json")}
    node = node_procs("apriltag_pose_node", params)
    node.proc.wait(timeout=60)
    assert node.proc.returncode == 2
    out = node.output()
    assert words in out
    assert "Traceback" not in out


def test_image_messages_to_grey():
    from sensor_msgs.msg import Image

    from certgrasp_ros.errors import InputError
    from certgrasp_ros.nodes.apriltag_pose_node import image_to_gray

    padded_row = bytes([255, 0, 0] * 3 + [0])  # step 10 > width * 3
    red_rgb = Image(height=2, width=3, encoding="rgb8", step=10, data=padded_row * 2)
    red_bgr = Image(height=2, width=3, encoding="bgr8", step=9, data=bytes([0, 0, 255] * 6))
    for msg in (red_rgb, red_bgr):
        grey = image_to_gray(msg)
        assert grey.shape == (2, 3) and np.all(grey == 76)  # 0.299 * 255
    mono = Image(height=2, width=2, encoding="mono8", step=2, data=bytes([1, 2, 3, 4]))
    assert image_to_gray(mono).tolist() == [[1, 2], [3, 4]]
    with pytest.raises(InputError, match="not supported"):
        image_to_gray(Image(height=1, width=1, encoding="16UC1", step=2, data=bytes(2)))
    with pytest.raises(InputError, match="do not hold"):
        image_to_gray(Image(height=2, width=2, encoding="mono8", step=2, data=bytes(3)))
