"""Mock hardware core (no ROS): mirror mode (ros2_control mock components) and bag playback."""

from certgrasp_ros.mock_hardware.mirror import MirrorHardware
from certgrasp_ros.mock_hardware.playback import PlaybackHardware, Recording

__all__ = ["MirrorHardware", "PlaybackHardware", "Recording"]
