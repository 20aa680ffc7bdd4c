"""Executor node `certgrasp_executor`: streams the certified trajectory as joint references.

Subscribes the latched `/certified_grasp/joint_trajectory` (+ `/certified_grasp/certificate`,
which must name that very trajectory by its digest) and `/joint_states`; `/execute_grasp`
(std_srvs/Trigger) starts streaming on `/yumi/joint_command` (sensor_msgs/JointState,
positions; header.frame_id = sequence number) at `stream_rate_hz`; `/cancel_grasp` stops and
holds the last reference. State, progress and tracking error go to `/executor/status`
(diagnostic_msgs/DiagnosticArray).

The stream runs in its own thread on absolute monotonic deadlines (a ROS timer drifts and
jitters with the executor's load); all rules live in certgrasp_ros.execution.

Parameters: the table `parameters.EXECUTOR`, documented in docs/ros.md.
"""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from certgrasp_ros.execution import (
    DeadlineTicker,
    JointStateMonitor,
    JointTrajectory,
    StreamSettings,
    StreamState,
    TrajectoryError,
    TrajectoryStreamer,
    certification_problem,
    limits_from_urdf,
    start_state_problem,
    trajectory_digest,
)
from certgrasp_ros.execution.object_check import ObjectVerdict, object_problem
from certgrasp_ros.nodes.node_support import (
    LATCHED_QOS,
    STREAM_QOS,
    declare_all,
    make_realtime,
    run_node,
)
from certgrasp_ros.nodes.parameters import EXECUTOR, settable
from certgrasp_ros.paths import urdf_path
from certgrasp_ros.ros_messages import (
    CERTIFICATE_STATUS_NAME,
    certificate_is_certified,
    joint_state_msg,
    status_msg,
    status_values,
    trajectory_from_msg,
)

STATUS_NAME = "certgrasp/executor"
_LEVEL = {
    StreamState.IDLE: DiagnosticStatus.OK,
    StreamState.STREAMING: DiagnosticStatus.OK,
    StreamState.SUCCEEDED: DiagnosticStatus.OK,
    StreamState.CANCELLED: DiagnosticStatus.WARN,
    StreamState.ABORTED: DiagnosticStatus.ERROR,
}
_SETTABLE = settable(EXECUTOR)


class ExecutorNode(Node):
    def __init__(self) -> None:
        super().__init__("certgrasp_executor")
        values = declare_all(self, EXECUTOR)
        # The stream and the checks read the parameters as attributes of the same names; a
        # change at run time (`_on_parameters`) sets the attribute.
        for name in _SETTABLE:
            setattr(self, name, values[name])
        self.realtime_priority = values["realtime_priority"]
        # A thread waking from its deadline sleep must get the GIL quickly: with Python's
        # default 5 ms switch interval, a busy callback thread can delay a tick by 5 ms.
        sys.setswitchinterval(0.0002)
        status_rate = values["status_rate_hz"]
        description = values["robot_description"]
        self.limits = limits_from_urdf(description or urdf_path("yumi.urdf"))
        self.add_on_set_parameters_callback(self._on_parameters)

        self._lock = threading.Lock()
        self.monitor = JointStateMonitor()
        self.trajectory: JointTrajectory | None = None
        self.trajectory_stamp: tuple[int, int] | None = None
        self.trajectory_sha256 = ""
        self.trajectory_error = ""
        self.certificate_stamp: tuple[int, int] | None = None
        self.certificate_ok = False
        self.certificate_values: dict[str, str] = {}
        self.certificate_received: float | None = None
        self.object_verdict: ObjectVerdict | None = None
        self.streamer: TrajectoryStreamer | None = None
        self.tracking_error = float("nan")
        self.max_tracking_error = 0.0
        self.late_ticks = 0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

        self.command_pub = self.create_publisher(JointState, "/yumi/joint_command", STREAM_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, "/executor/status", 10)
        self.create_subscription(
            JointTrajectoryMsg,
            "/certified_grasp/joint_trajectory",
            self._on_trajectory,
            LATCHED_QOS,
        )
        self.create_subscription(
            DiagnosticArray, "/certified_grasp/certificate", self._on_certificate, LATCHED_QOS
        )
        self.create_subscription(JointState, "/joint_states", self._on_joint_state, STREAM_QOS)
        self.create_subscription(Bool, "/object_in_q0", self._on_object_in_q0, 10)
        self.create_service(Trigger, "/execute_grasp", self._on_execute)
        self.create_service(Trigger, "/cancel_grasp", self._on_cancel)
        self.create_timer(1.0 / status_rate, self.publish_status)
        self.get_logger().info(
            f"ready: {len(self.limits.names())} joints with limits, "
            f"stream at {self.stream_rate_hz:g} Hz"
        )

    # --- parameters -------------------------------------------------------------------
    def _on_parameters(self, params) -> SetParametersResult:
        with self._lock:
            streaming = self.streamer is not None and self.streamer.state.active
        for p in params:
            if streaming and p.name in ("stream_rate_hz", "duration_factor", "duration_margin_s"):
                return SetParametersResult(
                    successful=False, reason=f"cannot change {p.name} while streaming"
                )
        for p in params:
            if p.name in _SETTABLE:
                setattr(self, p.name, p.value)
        return SetParametersResult(successful=True)

    # --- inputs -----------------------------------------------------------------------
    def _on_trajectory(self, msg: JointTrajectoryMsg) -> None:
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        try:
            traj = trajectory_from_msg(msg, self.limits.names())
            error = ""
        except TrajectoryError as exc:
            traj, error = None, str(exc)
            self.get_logger().error(f"trajectory rejected: {exc}")
        digest = trajectory_digest(traj) if traj is not None else ""
        with self._lock:
            self.trajectory, self.trajectory_stamp, self.trajectory_error = traj, stamp, error
            self.trajectory_sha256 = digest
        if traj is not None:
            self.get_logger().info(
                f"trajectory received: {len(traj.times)} points, "
                f"{traj.duration:.2f} s, {len(traj.joint_names)} joints"
            )

    def _on_certificate(self, msg: DiagnosticArray) -> None:
        with self._lock:
            self.certificate_stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            self.certificate_ok = certificate_is_certified(msg)
            self.certificate_values = status_values(msg, CERTIFICATE_STATUS_NAME)
            self.certificate_received = time.monotonic()

    def _on_object_in_q0(self, msg: Bool) -> None:
        with self._lock:
            self.object_verdict = ObjectVerdict(bool(msg.data), time.monotonic())

    def _on_joint_state(self, msg: JointState) -> None:
        self.monitor.update(msg.name, msg.position, time.monotonic())

    # --- services ---------------------------------------------------------------------
    def _refusal(self) -> str:
        """Why the current trajectory must not start now ('' when it may)."""
        if self.streamer is not None and self.streamer.state.active:
            return "already executing a trajectory (call /cancel_grasp first)"
        if self.trajectory is None:
            if self.trajectory_error:
                return f"the latest trajectory was rejected: {self.trajectory_error}"
            return "no certified trajectory received on /certified_grasp/joint_trajectory"
        if self.require_certificate:
            if self.certificate_stamp is None:
                return "no certificate received on /certified_grasp/certificate"
            if self.certificate_stamp != self.trajectory_stamp:
                if not self.certificate_ok:
                    return (
                        "the latest plan request was not certified: the previous "
                        "trajectory is not executed"
                    )
                return "the certificate does not belong to the latest trajectory (stamps differ)"
            if not self.certificate_ok:
                return "the latest trajectory is not certified"
            problem = certification_problem(
                self.trajectory, self.certificate_values, self.stream_rate_hz
            )
            if problem:
                return problem
        now = time.monotonic()
        problem = object_problem(
            self.require_object_in_q0,
            self.count_publishers("/object_in_q0"),
            self.object_verdict,
            self.certificate_received,
            now,
            self.object_verdict_max_age_s,
        )
        if problem:
            return problem
        names = self.trajectory.joint_names
        age = self.monitor.age(names, now)
        if age > self.joint_state_timeout_s:
            missing = self.monitor.missing(names)
            detail = (
                f"joint '{missing[0]}' never received"
                if missing
                else f"last full state {age:.2f} s ago"
            )
            limit = self.joint_state_timeout_s
            return f"no full joint state within {limit:g} s on /joint_states ({detail})"
        watchdog = self.state_timeout_cycles / self.stream_rate_hz
        if age > watchdog:  # the stream's watchdog would abort at its first tick
            return (
                f"no full joint state within {1e3 * watchdog:g} ms on /joint_states (last "
                f"{1e3 * age:.0f} ms ago; the watchdog allows {self.state_timeout_cycles} cycles "
                f"at {self.stream_rate_hz:g} Hz): the hardware is not streaming its state"
            )
        positions = self.monitor.positions(names)
        problem = start_state_problem(
            names, self.trajectory.start, positions, self.allowed_start_tolerance
        )
        return problem or ""

    def _on_execute(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            refusal = self._refusal()
            if refusal:
                response.success, response.message = False, refusal
                self.get_logger().warning(f"execute refused: {refusal}")
                return response
            settings = StreamSettings(
                rate_hz=self.stream_rate_hz,
                state_timeout_cycles=self.state_timeout_cycles,
                stalled_cycles=self.stalled_state_cycles,
                stalled_motion=self.stalled_motion,
                goal_tolerance=self.goal_tolerance,
                stopped_velocity_tolerance=self.stopped_velocity_tolerance,
                goal_time_s=self.goal_time,
                duration_factor=self.duration_factor,
                duration_margin_s=self.duration_margin_s,
            )
            streamer = TrajectoryStreamer(self.trajectory, self.limits, settings)
        self._stop_thread()
        with self._lock:
            self.streamer = streamer
            self.max_tracking_error = 0.0
            self.late_ticks = 0
            streamer.start(time.monotonic())
        self._stop.clear()
        self._thread = threading.Thread(
            target=self._stream, args=(streamer,), daemon=True, name="joint_command_stream"
        )
        self._thread.start()
        response.success = True
        response.message = (
            f"streaming {streamer.total} points over {streamer.trajectory.duration:.2f} s "
            f"at {settings.rate_hz:g} Hz on /yumi/joint_command"
        )
        self.get_logger().info(response.message)
        self.publish_status()
        return response

    def _on_cancel(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            streamer = self.streamer
            if streamer is None or not streamer.state.active:
                state = streamer.state.value if streamer else "idle"
                response.success, response.message = False, f"nothing to cancel (state {state})"
                return response
            streamer.cancel()
            response.success = True
            response.message = (
                f"cancelled at {100 * streamer.progress:.0f}%: holding the last reference"
            )
        self.get_logger().info(response.message)
        self.publish_status()
        return response

    # --- the stream -------------------------------------------------------------------
    def _stream(self, streamer: TrajectoryStreamer) -> None:
        names = list(streamer.trajectory.joint_names)
        if self.realtime_priority > 0:
            make_realtime(self.realtime_priority, self.get_logger())
        ticker = DeadlineTicker(1.0 / streamer.settings.rate_hz, spin_s=self.busy_wait_s)
        clock = self.get_clock()
        state = streamer.state
        while not self._stop.is_set():
            late = ticker.wait()
            now = time.monotonic()
            age = self.monitor.age(names, now)
            measured = self.monitor.positions(names)
            with self._lock:
                ref = streamer.step(now, age, measured)
                if late > 1.0 / streamer.settings.rate_hz:
                    self.late_ticks += 1
            if ref is not None:
                msg = joint_state_msg(names, ref.positions, clock.now().to_msg(), str(ref.seq))
                try:
                    self.command_pub.publish(msg)
                except RuntimeError:  # RCLError/InvalidHandle: the context is shutting down
                    return
                self._track(measured, ref.positions)
            if streamer.state is not state:
                state = streamer.state
                if state is StreamState.ABORTED:  # one severity per call site (rclpy)
                    self.get_logger().error(f"aborted: {streamer.reason}")
                else:
                    self.get_logger().info(f"{state.value}: {streamer.reason}")
                self.publish_status()
            if not streamer.state.active and not self.hold_stream:
                return

    def _track(self, current: np.ndarray | None, reference: np.ndarray) -> None:
        if current is None:
            return
        error = float(np.max(np.abs(current - reference)))
        with self._lock:
            self.tracking_error = error
            if self.streamer is not None and self.streamer.state.active:
                self.max_tracking_error = max(self.max_tracking_error, error)

    def _stop_thread(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    def publish_status(self) -> None:
        with self._lock:
            s = self.streamer
            state = s.state if s else StreamState.IDLE
            values = {
                "state": state.value,
                "progress": s.progress if s else 0.0,
                "points_streamed": s.streamed if s else 0,
                "points_total": s.total if s else 0,
                "seq": s.seq if s else 0,
                "stream_rate_hz": float(s.settings.rate_hz if s else self.stream_rate_hz),
                "tracking_error_rad": self.tracking_error,
                "max_tracking_error_rad": self.max_tracking_error,
                "late_ticks": self.late_ticks,
                # the watchdog's margin: the oldest joint state seen at a tick while streaming
                "max_state_age_ms": 1e3 * s.max_state_age_s if s else 0.0,
                "reason": s.reason if s else "",
                "trajectory_loaded": self.trajectory is not None,
                # which trajectory is held: a client waits for the one it published
                "trajectory_sha256": self.trajectory_sha256,
                # the two latched topics arrive in either order: execute once both are here
                "certificate_matched": self.trajectory is not None
                and self.certificate_stamp == self.trajectory_stamp,
                "joint_state_messages": self.monitor.messages,
                # matched on the publisher's side: these subscribers get every reference
                "command_subscribers": self.command_pub.get_subscription_count(),
            }
            message = state.value + (f": {s.reason}" if s and s.reason else "")
        try:
            self.status_pub.publish(
                status_msg(
                    STATUS_NAME, _LEVEL[state], message, values, self.get_clock().now().to_msg()
                )
            )
        except RuntimeError:  # RCLError/InvalidHandle: publishing after shutdown started
            pass

    def close(self) -> None:
        self._stop_thread()


def main(args: list[str] | None = None) -> int:
    return run_node(ExecutorNode, args, name="certgrasp_executor")


if __name__ == "__main__":
    raise SystemExit(main())
