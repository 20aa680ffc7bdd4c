"""Benchmark: the executor's /yumi/joint_command stream at 250 Hz over a 30 s trajectory.

Brings up mock hardware (mirror) and the executor as processes (as `ros2 run` would), hands
the executor a certified 30 s synthetic 16-joint YuMi trajectory on the latched topics, calls
/execute_grasp and records every command in a separate subscriber process. Prints, from the
publisher's header stamps and from the subscriber's receive times:
mean period (target: within 1% of 4 ms), 99th percentile |period - 4 ms| (target <= 2 ms),
dropped and repeated sequence numbers (target: none).

    .venv/bin/python bench/bench_stream_rate.py [--duration 30] [--rate 250]
        [--realtime-priority 50|0] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

_SUBSCRIBER = r"""
import json, os, sys, time
if int(sys.argv[4]) > 0:  # the receiver stands for the robot controller: give it the CPU too
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(sys.argv[4])))
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
rclpy.init(args=[])
node = rclpy.create_node("bench_stream_subscriber")
rows = []
def on_command(msg):
    rows.append((int(msg.header.frame_id), msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                 time.monotonic()))
node.create_subscription(JointState, "/yumi/joint_command", on_command,
                         QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
total, out = int(sys.argv[1]), sys.argv[2]
deadline = time.monotonic() + float(sys.argv[3])
print("ready", flush=True)
while time.monotonic() < deadline and (not rows or rows[-1][0] < total - 1 + 250):
    rclpy.spin_once(node, timeout_sec=0.1)
json.dump(rows, open(out, "w"))
node.destroy_node()
rclpy.try_shutdown()
"""


def _trajectory(duration: float, joints: list[str], start: list[float]) -> dict:
    """Smooth motion: each joint swings 0.3 rad out and back (far below velocity limits)."""
    points = []
    for k in range(int(duration * 10) + 1):
        t = k * 0.1
        s = 0.5 - 0.5 * math.cos(2 * math.pi * t / duration)
        q = [q0 + 0.3 * s * (1 if i % 2 else -1) for i, q0 in enumerate(start[:14])]
        points.append({"positions": q + [0.02 - 0.01 * s] * 2, "time_from_start": t})
    return {"joint_names": joints, "points": points}


def _node(name: str, params: dict, log: Path) -> subprocess.Popen:
    args = [sys.executable, "-m", f"certgrasp_ros.nodes.{name}", "--ros-args"]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    return subprocess.Popen(args, stdout=open(log, "w"), stderr=subprocess.STDOUT, cwd=REPO)


def _stats(periods_ms: list[float], target_ms: float) -> dict:
    import numpy as np

    p = np.asarray(periods_ms)
    err = np.abs(p - target_ms)
    return {
        "mean_period_ms": float(p.mean()),
        "mean_error_pct": float(100 * (p.mean() - target_ms) / target_ms),
        "p99_error_ms": float(np.percentile(err, 99)),
        "max_error_ms": float(err.max()),
        "std_ms": float(p.std()),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="trajectory length (s)")
    parser.add_argument("--rate", type=float, default=250.0, help="stream rate (Hz)")
    parser.add_argument(
        "--busy-wait", type=float, default=None, help="executor busy_wait_s (default: the node's)"
    )
    parser.add_argument(
        "--realtime-priority",
        type=int,
        default=50,
        help="executor realtime_priority (SCHED_FIFO; 50 = the node's default, 0 = normal "
        "scheduling); the subscriber (standing for the robot controller) gets the same, the "
        "mock hardware 10 less",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(215 + os.getpid() % 18))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_srvs.srv import Trigger
    from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

    from certgrasp_ros.execution import points_at_rate, trajectory_from_plan
    from certgrasp_ros.nodes.node_support import LATCHED_QOS
    from certgrasp_ros.ros_messages import certificate_msg, joint_trajectory_msg, status_values

    joints = [f"yumi_joint_{j}_{s}" for s in "rl" for j in (1, 2, 7, 3, 4, 5, 6)]
    joints += ["gripper_r_joint", "gripper_l_joint"]
    start = [0.3, -1.2, -0.5, 0.4, 0.2, 0.6, 0.1, -0.3, -1.2, 0.5, 0.4, -0.2, 0.6, -0.1, 0.02, 0.02]
    traj = trajectory_from_plan({"joint_trajectory": _trajectory(args.duration, joints, start)})
    total = points_at_rate(traj.duration, args.rate)
    tmp = Path(tempfile.mkdtemp(prefix="bench_stream_"))
    names = "[" + ",".join(joints) + "]"
    values = "[" + ",".join(repr(v) for v in start) + "]"
    procs = [
        _node(
            "mock_hardware_node",
            {
                "mode": "mirror",
                "joint_names": names,
                "initial_positions": values,
                "publish_rate_hz": args.rate,
                "realtime_priority": max(args.realtime_priority - 10, 0),
            },
            tmp / "mock.log",
        ),
        _node(
            "executor_node",
            {
                "stream_rate_hz": args.rate,
                "realtime_priority": args.realtime_priority,
                **({"busy_wait_s": args.busy_wait} if args.busy_wait is not None else {}),
            },
            tmp / "executor.log",
        ),
    ]
    rows_file = tmp / "rows.json"
    sub = subprocess.Popen(
        [
            sys.executable,
            "-c",
            _SUBSCRIBER,
            str(total),
            str(rows_file),
            str(args.duration + 60),
            str(args.realtime_priority),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    sub.stdout.readline()
    rclpy.init(args=[])
    node = rclpy.create_node("bench_stream")
    status: dict = {}
    node.create_subscription(
        DiagnosticArray, "/executor/status", lambda m: status.update(status_values(m)), 10
    )
    stamp = node.get_clock().now().to_msg()
    cert_pub = node.create_publisher(DiagnosticArray, "/certified_grasp/certificate", LATCHED_QOS)
    traj_pub = node.create_publisher(
        JointTrajectoryMsg, "/certified_grasp/joint_trajectory", LATCHED_QOS
    )
    cert_pub.publish(certificate_msg({"certificate": {"certified": True}}, stamp))
    traj_pub.publish(joint_trajectory_msg(traj, stamp))
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (
            status.get("trajectory_loaded") == "true"
            and int(status.get("joint_state_messages", 0)) > 0
        ):
            rclpy.spin_once(node, timeout_sec=0.1)
        while time.monotonic() < deadline and int(status.get("command_subscribers", 0)) < 2:
            rclpy.spin_once(node, timeout_sec=0.1)  # the executor's publisher must see both
        time.sleep(0.5)
        client = node.create_client(Trigger, "/execute_grasp")
        client.wait_for_service(timeout_sec=30)
        future = client.call_async(Trigger.Request())
        rclpy.spin_until_future_complete(node, future, timeout_sec=30)
        answer = future.result()
        if not answer or not answer.success:
            print(f"execute refused: {answer.message if answer else 'no answer'}", file=sys.stderr)
            return 1
        sub.wait(timeout=args.duration + 90)
        settle = time.monotonic() + 10
        while status.get("state") not in ("succeeded", "aborted") and time.monotonic() < settle:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            p.wait(timeout=15)
        node.destroy_node()
        rclpy.try_shutdown()

    rows = [r for r in json.loads(rows_file.read_text()) if 0 <= r[0] < total]
    seqs = [r[0] for r in rows]
    target = 1e3 / args.rate
    result = {
        "rate_hz": args.rate,
        "duration_s": traj.duration,
        "points_expected": total,
        "points_received": len(rows),
        "dropped": total - len(set(seqs)),
        "repeated": len(seqs) - len(set(seqs)),
        "out_of_order": sum(1 for a, b in zip(seqs, seqs[1:], strict=False) if b <= a),
        "publisher_stamps": _stats(
            [1e3 * (b[1] - a[1]) for a, b in zip(rows, rows[1:], strict=False)], target
        ),
        "receive_times": _stats(
            [1e3 * (b[2] - a[2]) for a, b in zip(rows, rows[1:], strict=False)], target
        ),
        "executor": {
            k: status.get(k)
            for k in ("state", "points_streamed", "late_ticks", "max_tracking_error_rad")
        },
        "cpus": os.cpu_count(),
        "load_avg_1min": os.getloadavg()[0],
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(
        f"stream {args.rate:g} Hz over {traj.duration:.1f} s: {len(rows)}/{total} points "
        f"received, {result['dropped']} dropped, {result['repeated']} repeated, "
        f"{result['out_of_order']} out of order"
    )
    for key in ("publisher_stamps", "receive_times"):
        s = result[key]
        print(
            f"  {key:17s} mean period {s['mean_period_ms']:.4f} ms ({s['mean_error_pct']:+.3f}%), "
            f"p99 |error| {s['p99_error_ms']:.3f} ms, max {s['max_error_ms']:.3f} ms"
        )
    print(
        f"  executor: {result['executor']}; load average {result['load_avg_1min']:.2f} on "
        f"{result['cpus']} cores"
    )
    ok = (
        abs(result["publisher_stamps"]["mean_error_pct"]) <= 1.0
        and result["receive_times"]["p99_error_ms"] <= 2.0
        and result["dropped"] == 0
        and result["repeated"] == 0
    )
    print(
        "  targets (mean within 1%, p99 <= 2 ms, no drops/repeats): " + ("met" if ok else "NOT met")
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
