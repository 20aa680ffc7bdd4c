"""Mock hardware node `certgrasp_mock_hardware`: `/yumi/joint_command` in, `/joint_states` out.

Mode `twin`: mirror, plus the object on the table pushed by the fingers at the streamed
joints (MuJoCo, forward kinematics of the URDF), its true pose and a colour camera looking at
it (nodes/mock_hardware_twin.py). Mode `mirror`: the state follows the command
(ros2_control mock components: NaN ignored,
`position_state_following_offset`, `disable_commands`, initial values per joint from
`initial_positions` or, if `initial_from_trajectory`, from the start of the latched
certified trajectory). Mode `playback`: recorded fake joint states from an MCAP rosbag2
(`bag`) replayed from the first command on; `/mock_hardware/divergence`
(diagnostic_msgs/DiagnosticArray) says how far the live commands are from the recording.
States are published at `publish_rate_hz` from a thread on absolute deadlines.

Parameters: the tables `parameters.MOCK_HARDWARE` and (twin mode) `MOCK_HARDWARE_TWIN`,
documented in docs/ros.md.
"""

from __future__ import annotations

import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from certgrasp_ros.errors import InputError
from certgrasp_ros.execution import DeadlineTicker
from certgrasp_ros.mock_hardware import MirrorHardware, PlaybackHardware, Recording
from certgrasp_ros.nodes.mock_hardware_twin import TwinPart
from certgrasp_ros.nodes.node_support import (
    LATCHED_QOS,
    STREAM_QOS,
    declare_all,
    make_realtime,
    run_node,
)
from certgrasp_ros.nodes.parameters import MOCK_HARDWARE
from certgrasp_ros.ros_messages import status_msg

DIVERGENCE_NAME = "certgrasp/mock_hardware/divergence"


class MockHardwareNode(Node):
    def __init__(self) -> None:
        super().__init__("certgrasp_mock_hardware")
        values = declare_all(self, MOCK_HARDWARE)
        self.mode = values["mode"]
        self.from_trajectory = values["initial_from_trajectory"]
        self.disable_commands = values["disable_commands"]
        self.priority = values["realtime_priority"]
        self.mirror: MirrorHardware | None = None
        self.playback: PlaybackHardware | None = None
        self.twin: TwinPart | None = None
        self._make_hardware(values)
        self.add_on_set_parameters_callback(self._on_parameters)

        self.state_pub = self.create_publisher(JointState, "/joint_states", STREAM_QOS)
        self.create_subscription(JointState, "/yumi/joint_command", self._on_command, STREAM_QOS)
        if self.mirror is not None:
            self.create_subscription(
                JointTrajectoryMsg,
                "/certified_grasp/joint_trajectory",
                self._on_trajectory,
                LATCHED_QOS,
            )
        else:
            self.divergence_pub = self.create_publisher(
                DiagnosticArray, "/mock_hardware/divergence", 10
            )
            self.create_timer(1.0 / values["divergence_rate_hz"], self.publish_divergence)
        # The state thread must get the GIL back quickly after its deadline sleep: with
        # Python's default 5 ms switch interval a service callback (a parameter change) can
        # hold it for several periods, which the executor's watchdog reads as lost states.
        sys.setswitchinterval(0.0002)
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._publish_loop,
            args=(1.0 / values["publish_rate_hz"],),
            daemon=True,
            name="joint_state_stream",
        )
        self._thread.start()
        self.get_logger().info(
            f"mock hardware in {self.mode} mode at {values['publish_rate_hz']:g} Hz"
        )

    def _make_hardware(self, values: dict) -> None:
        """The mirror (and twin) or the playback of the mode; InputError on a bad setup."""
        names = values["joint_names"] or []
        initial = values["initial_positions"] or []
        offset, bag = values["position_state_following_offset"], values["bag"]
        if self.mode in ("mirror", "twin"):
            if initial and len(initial) != len(names):
                raise InputError(
                    f"initial_positions has {len(initial)} values for {len(names)} joint_names"
                )
            seed = dict(zip(names, initial, strict=True)) if initial else {}
            self.mirror = MirrorHardware(names, seed, offset, self.disable_commands)
            if self.mode == "twin":
                self.twin = TwinPart(self, self.mirror)
        elif self.mode == "playback":
            if not bag:
                raise InputError("mode playback needs the parameter bag (a rosbag2 directory)")
            recording = Recording.from_bag(
                bag, values["bag_state_topic"], values["bag_command_topic"]
            )
            self.playback = PlaybackHardware(recording)
            rec = self.playback.recording
            self.get_logger().info(
                f"playback of {bag}: {len(rec.times)} states, "
                f"{rec.duration:.2f} s after the {rec.aligned_to}"
            )
        else:
            raise InputError(f"mode must be mirror, twin or playback, got '{self.mode}'")

    def _on_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == "disable_commands" and self.mirror is not None:
                self.mirror.disable_commands = bool(p.value)
            elif p.name == "position_state_following_offset" and self.mirror is not None:
                self.mirror.offset = float(p.value)
            elif p.name == "initial_from_trajectory":
                self.from_trajectory = bool(p.value)
        return SetParametersResult(successful=True)

    def _on_command(self, msg: JointState) -> None:
        hardware = (self.twin and self.twin.twin) or self.mirror or self.playback
        hardware.command(msg.name, msg.position, time.monotonic())

    def _on_trajectory(self, msg: JointTrajectoryMsg) -> None:
        if self.from_trajectory and msg.points:
            self.mirror.seed(msg.joint_names, msg.points[0].positions)

    def _publish_loop(self, period: float) -> None:
        if self.priority > 0:
            make_realtime(self.priority, self.get_logger())
        ticker = DeadlineTicker(period)
        clock = self.get_clock()
        while not self._stop.is_set():
            ticker.wait()
            if self.twin is not None:
                self.twin.tick(time.monotonic(), clock.now().to_msg())
            if self.mirror is not None:
                names, pos, vel = self.mirror.state()
            else:
                names, pos, vel = self.playback.state(time.monotonic())
            if not names:
                continue
            msg = JointState(name=names, position=pos, velocity=vel)
            msg.header.stamp = clock.now().to_msg()
            try:
                self.state_pub.publish(msg)
            except RuntimeError:  # RCLError/InvalidHandle: the context is shutting down
                return

    def publish_divergence(self) -> None:
        summary = self.playback.divergence()
        level = DiagnosticStatus.OK if summary["started"] else DiagnosticStatus.WARN
        message = (
            f"max divergence {summary['max_divergence_rad']:.4f} rad over "
            f"{summary['commands']} commands"
            if summary["started"]
            else "waiting for the first command"
        )
        self.divergence_pub.publish(
            status_msg(DIVERGENCE_NAME, level, message, summary, self.get_clock().now().to_msg())
        )

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        if self.twin is not None:
            self.twin.close()


def main(args: list[str] | None = None) -> int:
    return run_node(MockHardwareNode, args, name="certgrasp_mock_hardware")


if __name__ == "__main__":
    raise SystemExit(main())
