"""Mock hardware core (no ROS): mirror mode (ros2_control mock components), bag playback, and
the physics twin (mirror + the object pushed by the fingers)."""

from certgrasp_ros.mock_hardware.mirror import MirrorHardware
from certgrasp_ros.mock_hardware.playback import PlaybackHardware, Recording
from certgrasp_ros.mock_hardware.twin import TwinHardware, TwinSettings

__all__ = ["MirrorHardware", "PlaybackHardware", "Recording", "TwinHardware", "TwinSettings"]
