"""Planner node `certgrasp_planner`: `/plan_grasp` (std_srvs/Trigger) plans a certified grasp.

The answer is `success` + one line (solve time, Q0 range, plan file) or `success: false` +
the reason. A certified plan goes out on latched (transient-local) topics, all stamped
alike: `/certified_grasp/joint_trajectory` (trajectory_msgs/JointTrajectory),
`/certified_grasp/markers` (visualization_msgs/MarkerArray: object, finger paths, Q0 box)
and `/certified_grasp/certificate` (diagnostic_msgs/DiagnosticArray, key/values).

Planning runs in a worker process (planning_job.PlanWorker), so this node keeps answering:
a request during planning is refused with "busy" at once, parameters stay settable, and a
call that overruns `time_limit_s` (times the ranges tried, see `theta_range_deg`) +
`time_limit_grace_s` is ended by killing the worker.

Parameters: the table `parameters.PLANNER`, documented in docs/ros.md.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg
from visualization_msgs.msg import MarkerArray

from certgrasp_ros.errors import InputError
from certgrasp_ros.execution import TrajectoryError, trajectory_from_plan
from certgrasp_ros.nodes.node_support import LATCHED_QOS, declare_all, run_node
from certgrasp_ros.nodes.parameters import PLANNER, SOLVERS
from certgrasp_ros.nodes.planning_job import PlanWorker
from certgrasp_ros.plan_request import (
    PlanRequest,
    planar_pose_in_grasp_frame,
    request_ranges,
)
from certgrasp_ros.ros_messages import certificate_msg, joint_trajectory_msg, markers_msg


class PlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("certgrasp_planner")
        values = declare_all(self, PLANNER)
        problem = self._check({p: values[p] for p in self._checked})
        if problem:
            raise InputError(problem)
        self.add_on_set_parameters_callback(self._on_parameters)

        self._busy = threading.Lock()
        self._busy_since = 0.0
        self._pose: PoseStamped | None = None
        self._pose_time = 0.0
        self.worker = PlanWorker()
        self.worker.start()
        self.traj_pub = self.create_publisher(
            JointTrajectoryMsg, "/certified_grasp/joint_trajectory", LATCHED_QOS
        )
        self.markers_pub = self.create_publisher(
            MarkerArray, "/certified_grasp/markers", LATCHED_QOS
        )
        self.cert_pub = self.create_publisher(
            DiagnosticArray, "/certified_grasp/certificate", LATCHED_QOS
        )
        self.create_subscription(PoseStamped, "/object_pose", self._on_pose, 10)
        self.create_service(
            Trigger, "/plan_grasp", self._on_plan, callback_group=ReentrantCallbackGroup()
        )
        self.get_logger().info("ready: call /plan_grasp (std_srvs/srv/Trigger)")

    # --- parameters -------------------------------------------------------------------
    _checked = ("object", "solver", "output_dir", "plan_file", "q0_box")

    @staticmethod
    def _check(values: dict) -> str:
        """Why these parameter values are unusable ('' if fine). Ranges are in descriptors."""
        if "solver" in values and values["solver"] not in SOLVERS:
            return f"solver must be one of {', '.join(SOLVERS)}, got '{values['solver']}'"
        if values.get("q0_box"):
            from certgrasp_ros.verifier.certificate import parse_q0_box

            try:
                parse_q0_box(values["q0_box"])
            except InputError as exc:
                return f"q0_box: {exc}"
        if "output_dir" in values and not str(values["output_dir"]).strip():
            return "output_dir must not be empty"
        if values.get("plan_file"):
            if not Path(values["plan_file"]).is_file():
                return f"plan_file {values['plan_file']} does not exist"
            from certgrasp_ros.plan_file import load_plan

            try:
                load_plan(values["plan_file"])  # a readable plan; verified when planning
            except InputError as exc:
                return f"plan_file: {exc}"
        if "object" in values:
            from certgrasp_ros.geometry.objects import load_object

            try:
                load_object(values["object"])
            except InputError as exc:
                return f"object '{values['object']}': {exc}"
        return ""

    def _on_parameters(self, params) -> SetParametersResult:
        problem = self._check({p.name: p.value for p in params if p.name in self._checked})
        if problem:
            self.get_logger().warning(f"parameter change rejected: {problem}")
        return SetParametersResult(successful=not problem, reason=problem)

    def _on_pose(self, msg: PoseStamped) -> None:
        self._pose, self._pose_time = msg, time.monotonic()

    def _goal(self) -> tuple[float, float, float]:
        if not self.get_parameter("use_detected_pose").value:
            return tuple(
                float(self.get_parameter(n).value) for n in ("goal_x", "goal_y", "goal_yaw")
            )
        if self._pose is None:
            raise InputError("use_detected_pose is set but no pose arrived on /object_pose")
        age = time.monotonic() - self._pose_time
        timeout = self.get_parameter("detected_pose_timeout_s").value
        if age > timeout:
            raise InputError(f"the latest /object_pose is {age:.1f} s old (timeout {timeout:g} s)")
        return self._pose_in_grasp_frame(self._pose)

    def _pose_in_grasp_frame(self, msg: PoseStamped) -> tuple[float, float, float]:
        """(x, y, yaw) of a detected pose in the grasp frame (no tf2: the grasp frame's pose in
        the base frame comes from the robot configuration)."""
        from certgrasp_ros.robot.config import load_robot_config

        cfg = load_robot_config(self.get_parameter("robot").value)
        p, q = msg.pose.position, msg.pose.orientation
        return planar_pose_in_grasp_frame(
            msg.header.frame_id,
            (p.x, p.y, p.z),
            (q.x, q.y, q.z, q.w),
            cfg.base_frame,
            cfg.grasp_xyz,
            cfg.grasp_rpy,
        )

    def _request(self) -> PlanRequest:
        value = lambda name: self.get_parameter(name).value  # noqa: E731
        return PlanRequest(
            object=value("object"),
            goal=self._goal(),
            steps=int(value("steps")),
            theta_range_deg=float(value("theta_range_deg")),
            q0_box=value("q0_box"),
            solver=value("solver"),
            time_limit_s=float(value("time_limit_s")),
            output_dir=value("output_dir"),
            plan_file=value("plan_file"),
            robot=value("robot"),
        )

    # --- the service ------------------------------------------------------------------
    def _on_plan(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self._busy.acquire(blocking=False):
            response.success = False
            response.message = (
                f"busy: planning since {time.monotonic() - self._busy_since:.1f} s, "
                "try again when it answers"
            )
            return response
        try:
            self._busy_since = time.monotonic()
            response.success, response.message = self._plan()
        finally:
            self._busy.release()
        # rclpy refuses one call site logging at two severities: two call sites
        if response.success:
            self.get_logger().info(f"/plan_grasp: {response.message}")
        else:
            self.get_logger().warning(f"/plan_grasp: {response.message}")
        return response

    def _plan(self) -> tuple[bool, str]:
        from certgrasp_ros.verifier.certificate import parse_q0_box

        try:
            req = self._request()
            box = parse_q0_box(req.q0_box or None)
            ranges = 1 if req.plan_file else len(request_ranges(req, box))
        except InputError as exc:
            return False, str(exc)
        grace = float(self.get_parameter("time_limit_grace_s").value)
        limit = req.time_limit_s * ranges + grace
        if req.plan_file:
            self.get_logger().info(f"loading {req.plan_file} (its certificate is recomputed)")
        else:
            self.get_logger().info(f"planning {req.object}, goal {req.goal} ({req.solver})")
        try:
            answer = self.worker.run(req, limit)
        except TimeoutError as exc:
            return False, str(exc)
        if answer.get("traceback"):
            self.get_logger().error(answer["traceback"])
        if not answer.get("ok"):
            return False, answer["message"]
        plan = answer["plan"]
        stamp = self.get_clock().now().to_msg()
        if not answer["certified"]:
            self.cert_pub.publish(certificate_msg(plan, stamp))  # the executor now refuses
            return False, answer["message"]
        try:
            traj = trajectory_from_plan(plan)
        except TrajectoryError as exc:
            return False, f"certified plan has an unusable joint trajectory: {exc}"
        self.cert_pub.publish(certificate_msg(plan, stamp))
        self.markers_pub.publish(markers_msg(plan, stamp))
        self.traj_pub.publish(joint_trajectory_msg(traj, stamp))
        return True, answer["message"]

    def close(self) -> None:
        self.worker.stop()


def main(args: list[str] | None = None) -> int:
    return run_node(PlannerNode, args, threads=4, name="certgrasp_planner")


if __name__ == "__main__":
    raise SystemExit(main())
