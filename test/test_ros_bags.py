"""rosbag2 (MCAP) record and play on a live graph; clear errors for bad bags."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
import yaml
from conftest import REPO, YUMI_JOINTS, fixture_trajectory, publish_plan, wait_for
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from certgrasp_ros.bags import BagError, bag_summary, read_messages
from certgrasp_ros.bags.player import BagPlayer
from certgrasp_ros.bags.recorder import BagRecorder
from certgrasp_ros.nodes.node_support import LATCHED_QOS, STREAM_QOS
from certgrasp_ros.ros_messages import joint_state_msg


def record_states(probe, path, n=60):
    """Publish a latched plan, then n joint states at 100 Hz, all recorded to `path`."""
    pubs = publish_plan(probe, fixture_trajectory(duration=1.0))
    state_pub = probe.node.create_publisher(JointState, "/joint_states", STREAM_QOS)
    recorder = BagRecorder(probe.node, path, ["/joint_states", "/certified_grasp/joint_trajectory"])
    wait_for(lambda: len(recorder._connections) == 2, 30, "recorder discovering both topics")
    time.sleep(1.0)  # let the recorder's subscriptions match the publishers
    for k in range(n):
        stamp = probe.node.get_clock().now().to_msg()
        state_pub.publish(joint_state_msg(YUMI_JOINTS, [0.001 * k] * 16, stamp, str(k)))
        time.sleep(0.01)
    wait_for(lambda: recorder.counts["/joint_states"] >= n, 30, "all states recorded")
    counts = recorder.close()
    del pubs
    return counts


@pytest.mark.ros
def test_record_writes_a_rosbag2_mcap_with_qos_and_plays_it_back(probe, tmp_path):
    bag = tmp_path / "run"
    counts = record_states(probe, bag)
    assert counts == {"/joint_states": 60, "/certified_grasp/joint_trajectory": 1}
    assert (bag / "run.mcap").is_file()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == 61
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topics["/joint_states"]["topic_metadata"]["type"] == "sensor_msgs/msg/JointState"
    assert "transient_local" in str(topics["/certified_grasp/joint_trajectory"]["topic_metadata"])
    summary = bag_summary(bag)
    assert summary["topics"]["/certified_grasp/joint_trajectory"]["latched"]
    assert not summary["topics"]["/joint_states"]["latched"]
    msgs = read_messages(bag, ["/joint_states"])
    assert [m.header.frame_id for _, _, m in msgs] == [str(k) for k in range(60)]

    # play it into the graph at double speed; a late subscriber still gets the latched plan
    probe.subscribe(JointState, "/replayed/none", 10)  # keeps the probe busy on another topic
    seen = []
    sub = probe.node.create_subscription(
        JointState, "/joint_states", lambda m: seen.append(m.header.frame_id), 200
    )
    player = BagPlayer(probe.node, bag, rate=2.0)
    time.sleep(1.0)
    player.play()
    wait_for(lambda: len(seen) >= 60, 30, "replayed joint states")
    assert seen == [str(k) for k in range(60)]
    latched = []
    probe.node.create_subscription(
        JointTrajectoryMsg, "/certified_grasp/joint_trajectory", latched.append, LATCHED_QOS
    )
    wait_for(lambda: latched, 30, "the latched plan from the player")
    assert list(latched[0].joint_names) == YUMI_JOINTS
    probe.node.destroy_subscription(sub)


@pytest.mark.ros
def test_bad_bags_give_one_clear_line(tmp_path, probe):
    with pytest.raises(BagError, match="does not exist"):
        read_messages(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="not a rosbag2 directory"):
        read_messages(tmp_path / "empty")
    bag = tmp_path / "run"
    record_states(probe, bag, n=40)
    mcap = bag / "run.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])  # a bag cut short by a crash
    with pytest.raises(BagError, match=r"corrupted|cannot be opened"):
        read_messages(bag, ["/joint_states"])
    good = tmp_path / "good"
    record_states(probe, good, n=5)
    with pytest.raises(BagError, match="has no topic /camera/image_raw"):
        read_messages(good, ["/camera/image_raw"])


@pytest.mark.slow
def test_bag_cli_info_and_errors(tmp_path):
    missing = subprocess.run(
        [sys.executable, "-m", "certgrasp_ros.cli.main", "bag", "play", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert missing.returncode == 2
    assert missing.stderr.strip() == f"certgrasp bag: error: bag {tmp_path / 'nope'} does not exist"
    shipped = REPO / "test" / "data" / "bags" / "fixture_square_joint_states"
    info = subprocess.run(
        [sys.executable, "-m", "certgrasp_ros.cli.main", "bag", "info", str(shipped)],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert info.returncode == 0, info.stderr
    assert "/joint_states  sensor_msgs/msg/JointState" in info.stdout
    assert (
        "/certified_grasp/joint_trajectory  trajectory_msgs/msg/JointTrajectory  1  "
        "(transient local)" in info.stdout
    )
