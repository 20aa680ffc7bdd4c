"""Run the whole graph once: plan a certified grasp, execute it on mock hardware, record a bag.

Starts the nodes as their own processes, as `ros2 run` would (mock hardware in playback
mode on the shipped recording of the default plan, planner, executor), calls `/plan_grasp`
and `/execute_grasp` through real service clients, records the run to an MCAP rosbag2 and
prints a short summary: certified or not, solve time, streamed points, rate, tracking error,
bag path. Exit code 0 when a certified grasp was executed to the end, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from certgrasp_ros.errors import InputError, NotCertifiedError
from certgrasp_ros.paths import config_path, share_dir

DEFAULT_BAG = "default_plan_joint_states"  # test/data/bags/<this>: mirror run of the default plan
RECORD_TOPICS = [
    "/joint_states",
    "/yumi/joint_command",
    "/executor/status",
    "/certified_grasp/joint_trajectory",
    "/certified_grasp/markers",
    "/certified_grasp/certificate",
    "/mock_hardware/divergence",
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--hardware",
        choices=("playback", "mirror"),
        default="playback",
        help="mock hardware mode (default: playback of the shipped recording)",
    )
    parser.add_argument(
        "--bag",
        default=None,
        help=f"recording for playback (default: test/data/bags/{DEFAULT_BAG})",
    )
    parser.add_argument(
        "--plan-file",
        default=None,
        help="load this precomputed plan (re-verified) instead of planning",
    )
    parser.add_argument("--object", default=None, help="object to plan for (default: params file)")
    parser.add_argument("--out", default="out", help="directory for the bag, plans and node logs")
    parser.add_argument(
        "--record-to", default=None, help="bag path (default: <out>/demo_bag_<UTC time>)"
    )
    parser.add_argument(
        "--record-topics", nargs="+", default=RECORD_TOPICS, help="topics recorded to the bag"
    )
    parser.add_argument("--timeout", type=float, default=300.0, help="give up after S seconds")


def default_bag() -> Path:
    """The shipped recording (source tree test/data/bags, or an installed share/.../bags)."""
    root = share_dir()
    for candidate in (root / "test" / "data" / "bags" / DEFAULT_BAG, root / "bags" / DEFAULT_BAG):
        if candidate.is_dir():
            return candidate
    return root / "test" / "data" / "bags" / DEFAULT_BAG


class _Graph:
    """The node processes of one demo run, with their logs."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs: list = []

    def start(self, name: str, params_file: Path | None, params: dict[str, str]) -> None:
        args = [sys.executable, "-m", f"certgrasp_ros.nodes.{name}_node", "--ros-args"]
        if params_file is not None:
            args += ["--params-file", str(params_file)]
        for key, value in params.items():
            args += ["-p", f"{key}:={value}"]
        log = open(self.log_dir / f"{name}.log", "w")  # noqa: SIM115 (closed in stop)
        self._logs.append(log)
        self.procs[name] = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)

    def dead(self) -> str:
        """Name and exit code of a node that stopped, '' while all run."""
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                return f"{name} exited with code {proc.returncode} (log: {self.log_dir / name}.log)"
        return ""

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
        for log in self._logs:
            log.close()


def main(args: argparse.Namespace) -> int:
    stamp = time.strftime("%Y%m%d_%H%M%S", time.gmtime())
    out = Path(args.out)
    bag_out = Path(args.record_to) if args.record_to else out / f"demo_bag_{stamp}"
    if bag_out.exists():
        raise InputError(f"bag output {bag_out} already exists")
    playback_bag = Path(args.bag) if args.bag else default_bag()
    if args.hardware == "playback":
        from certgrasp_ros.bags.reading import bag_summary

        bag_summary(playback_bag)  # a missing or broken recording is one clear line, now
    if args.plan_file and not Path(args.plan_file).is_file():
        raise InputError(f"plan file {args.plan_file} does not exist")
    log_dir = out / f"demo_logs_{stamp}"
    log_dir.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    graph = _Graph(log_dir)
    mock = {"mode": args.hardware}
    if args.hardware == "playback":
        mock["bag"] = str(playback_bag)
    planner = {"output_dir": str(out / "plans")}
    if args.plan_file:
        planner["plan_file"] = str(Path(args.plan_file).resolve())
    if args.object:
        planner["object"] = args.object
    graph.start("mock_hardware", config_path("mock_hardware.params.yaml"), mock)
    graph.start("planner", config_path("planner.params.yaml"), planner)
    graph.start("executor", config_path("executor.params.yaml"), {})
    try:
        return _run(args, graph, bag_out, playback_bag)
    finally:
        graph.stop()


def _run(args: argparse.Namespace, graph: _Graph, bag_out: Path, playback_bag: Path) -> int:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    from certgrasp_ros.bags.recorder import BagRecorder
    from certgrasp_ros.nodes.node_support import STREAM_QOS
    from certgrasp_ros.ros_messages import status_values, to_seconds

    deadline = time.monotonic() + args.timeout
    rclpy.init(args=[])
    node = rclpy.create_node("certgrasp_demo")
    executor = MultiThreadedExecutor(num_threads=2)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    latest: dict[str, dict] = {}
    commands: list[tuple[int, float]] = []  # (seq, stamp s)
    node.create_subscription(
        DiagnosticArray,
        "/executor/status",
        lambda m: latest.__setitem__("executor", status_values(m)),
        10,
    )
    node.create_subscription(
        DiagnosticArray,
        "/mock_hardware/divergence",
        lambda m: latest.__setitem__("divergence", status_values(m)),
        10,
    )
    commands_sub = node.create_subscription(
        JointState,
        "/yumi/joint_command",
        lambda m: commands.append((int(m.header.frame_id or -1), to_seconds(m.header.stamp))),
        QoSProfile(depth=1000, reliability=STREAM_QOS.reliability),
    )
    node.create_timer(0.05, lambda: None)  # keeps the executor waking for new clients
    recorder = BagRecorder(node, bag_out, args.record_topics)
    spinner.start()

    def remaining() -> float:
        left = deadline - time.monotonic()
        if left <= 0:
            raise NotCertifiedError(f"demo timed out after {args.timeout:g} s")
        return left

    def wait(predicate, what: str) -> None:
        while not predicate():
            if graph.dead():
                raise NotCertifiedError(f"{graph.dead()} while waiting for {what}")
            if remaining() <= 0:
                break
            time.sleep(0.05)

    def call(name: str) -> Trigger.Response:
        client = node.create_client(Trigger, name)
        wait(lambda: client.service_is_ready(), f"the service {name}")
        future = client.call_async(Trigger.Request())
        wait(future.done, f"the answer of {name}")
        node.destroy_client(client)
        return future.result()

    try:
        print(
            f"certgrasp demo: nodes up (mock hardware: {args.hardware}"
            + (f" of {playback_bag}" if args.hardware == "playback" else "")
            + ")",
            flush=True,
        )
        planned = call("/plan_grasp")
        print(
            f"  /plan_grasp:    {'OK' if planned.success else 'FAILED'} - {planned.message}",
            flush=True,
        )
        if not planned.success:
            raise NotCertifiedError(planned.message)
        wait(
            lambda: (
                latest.get("executor", {}).get("trajectory_loaded") == "true"
                and int(latest["executor"].get("joint_state_messages", "0")) > 0
            ),
            "the executor to hold the trajectory and joint states",
        )
        streams = [t for t in ("/yumi/joint_command", "/joint_states") if t in args.record_topics]
        wait(
            lambda: recorder.matched(streams) and commands_sub.get_publisher_count() > 0,
            "the recorder to connect to the command stream",
        )
        executed = call("/execute_grasp")
        print(
            f"  /execute_grasp: {'OK' if executed.success else 'REFUSED'} - {executed.message}",
            flush=True,
        )
        if not executed.success:
            raise NotCertifiedError(f"execution refused: {executed.message}")
        wait(
            lambda: (
                latest.get("executor", {}).get("state") in ("succeeded", "aborted", "cancelled")
            ),
            "the end of the stream",
        )
        time.sleep(0.6)  # let the last states and a divergence report reach the bag
        status = latest["executor"]
        counts = recorder.close()
        _summary(planned.message, status, latest.get("divergence"), commands, bag_out, counts)
        return 0 if status["state"] == "succeeded" else 1
    finally:
        recorder.close()
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.try_shutdown()


def _summary(
    plan_message: str,
    status: dict,
    divergence: dict | None,
    commands: list[tuple[int, float]],
    bag: Path,
    counts: dict[str, int],
) -> None:
    import numpy as np

    total, streamed = int(status["points_total"]), int(status["points_streamed"])
    stream = [(s, t) for s, t in commands if 0 <= s < total]
    seqs = np.array([s for s, _ in stream])
    stamps = np.array([t for _, t in stream])
    gaps = int(np.sum(np.diff(seqs) != 1)) if len(seqs) > 1 else 0
    missing = total - len(set(seqs.tolist()))
    if len(stamps) > 1:
        periods = np.diff(stamps) * 1e3
        rate = (
            f"{1e3 / periods.mean():.1f} Hz (mean period {periods.mean():.3f} ms, p99 "
            f"|period - 4 ms| {np.percentile(np.abs(periods - 4.0), 99):.2f} ms)"
        )
    else:
        rate = "n/a"
    print(f"  certified:      yes - {plan_message}")
    print(
        f"  execution:      {status['state']}"
        + (f" ({status['reason']})" if status.get("reason") else "")
    )
    print(
        f"  streamed:       {streamed}/{total} points at {rate}; received here: {len(seqs)} "
        f"({missing} missing, {gaps} sequence gaps)"
    )
    print(
        f"  tracking error: max {float(status['max_tracking_error_rad']):.4f} rad "
        "(|/joint_states - latest reference|)"
    )
    if divergence:
        print(
            f"  divergence:     max {float(divergence['max_divergence_rad']):.4f} rad, rms "
            f"{float(divergence['rms_divergence_rad']):.4f} rad between the commands and the "
            "recording"
        )
    print(f"  bag:            {bag} ({sum(counts.values())} messages)")
