"""rosbag2 (MCAP) recording and playback with `rosbags`, no ROS installation needed.

`reading` is plain Python (checks, message loading); `recorder` and `player` attach to an
rclpy node. Bags are written as ROS 2 Jazzy rosbag2 version 9 with MCAP storage and the
offered QoS of every topic, so `ros2 bag info/play` on a full ROS install reads them and
latched (transient-local) topics replay as latched.
"""

from certgrasp_ros.bags.reading import BagError, bag_summary, open_bag, read_messages

__all__ = ["BagError", "bag_summary", "open_bag", "read_messages"]
