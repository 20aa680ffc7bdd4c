"""Run the whole graph once: plan a certified grasp, execute it on mock hardware, record a bag.

Starts the nodes as their own processes, as `ros2 run` would (mock hardware in playback mode
on the shipped recording of the default plan, planner, executor, apriltag_pose), calls
`/plan_grasp`, checks with apriltag_pose on the shipped camera frame of the object (the
square of the default plan, or the T) that it lies in the certified Q0, calls
`/execute_grasp` (real service clients), records the run to an MCAP rosbag2 and prints a
short summary: certified or not, solve time, object placement, streamed points, rate,
tracking error, bag path. Exit code 0 when a certified grasp was executed to the end, 1
otherwise.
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
# The default plan: `certgrasp plan square --robot yumi --steps 4 --theta 10
# --q0=-0.003,0.003,-0.003,0.003,-6,6` (deterministic). The box doubles the orientation
# error the placement check accepts (the plan's own inner box without it: +-3 deg).
DEMO_OBJECT, DEMO_STEPS, DEMO_THETA_DEG = "square", 4, 10.0
DEMO_Q0_BOX = "-0.003,0.003,-0.003,0.003,-6,6"
SHIPPED_TOPICS = [
    "/joint_states",
    "/yumi/joint_command",
    "/certified_grasp/joint_trajectory",
    "/certified_grasp/certificate",
]  # what the shipped playback recordings hold
CAMERA_BAG = "camera_poses"  # test/data/bags/<this>: D415 frames of the tagged T (perception)
# Per object, the shipped camera recording whose first frame shows it inside its plan's Q0
# (made by certgrasp_ros.perception.camera_bag; camera_square: inside the default plan's Q0)
CAMERA_BAGS = {"T": CAMERA_BAG, DEMO_OBJECT: "camera_square"}
CAMERA_WINDOW_S = 0.25  # the camera bag's first frame pair: the object placed inside Q0
RECORD_TOPICS = [
    "/joint_states",
    "/yumi/joint_command",
    "/executor/status",
    "/certified_grasp/joint_trajectory",
    "/certified_grasp/markers",
    "/certified_grasp/certificate",
    "/mock_hardware/divergence",
    "/object_pose",
    "/object_in_q0",
    "/object_placement",
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--plan",
        choices=("live", "squeeze"),
        default="live",
        help="live (default): the planner node plans --object with the YuMi constraints "
        "(MIQP, verifier, joint trajectory); squeeze: a hand-made two-gripper squeeze of a "
        "diamond, certified by the verifier, loaded by the planner node",
    )
    parser.add_argument(
        "--plan-file", default=None, help="load this precomputed plan (re-verified) instead"
    )
    parser.add_argument(
        "--object", default=DEMO_OBJECT, help=f"object for --plan live (default {DEMO_OBJECT})"
    )
    parser.add_argument(
        "--steps",
        type=int,
        default=DEMO_STEPS,
        help=f"time steps for --plan live (default {DEMO_STEPS})",
    )
    parser.add_argument(
        "--theta",
        type=float,
        default=DEMO_THETA_DEG,
        help=f"rotational range +-deg for --plan live (default {DEMO_THETA_DEG:g})",
    )
    parser.add_argument(
        "--q0",
        default=DEMO_Q0_BOX,
        metavar="x1,x2,y1,y2,th1,th2",
        help="box of initial poses the --plan live plan must certify (m, deg; '' for none; "
        f"default {DEMO_Q0_BOX})",
    )
    parser.add_argument(
        "--hardware",
        choices=("auto", "playback", "mirror"),
        default="auto",
        help="mock hardware mode; auto: playback of the shipped recording for the default "
        "plan (live square), mirror for any other plan (no recording of it exists)",
    )
    parser.add_argument(
        "--bag",
        default=None,
        help=f"recording for playback (default: test/data/bags/{DEFAULT_BAG})",
    )
    parser.add_argument(
        "--camera",
        choices=("auto", "bag", "none"),
        default="auto",
        help="bag: start apriltag_pose on the shipped camera frame and execute only if the "
        "detected object lies in Q0; auto (default): bag when a camera recording of the "
        f"object is shipped ({', '.join(CAMERA_BAGS)}), none otherwise",
    )
    parser.add_argument(
        "--camera-bag",
        default=None,
        help="camera recording (default: test/data/bags/ "
        + ", ".join(f"{b} for {o}" for o, b in CAMERA_BAGS.items())
        + f", else {CAMERA_BAG})",
    )
    parser.add_argument("--out", default="out", help="directory for the bag, plans and node logs")
    parser.add_argument(
        "--record-to", default=None, help="bag path (default: <out>/demo_bag_<UTC time>)"
    )
    parser.add_argument(
        "--record-topics", nargs="+", default=RECORD_TOPICS, help="topics recorded to the bag"
    )
    parser.add_argument("--timeout", type=float, default=300.0, help="give up after S seconds")


def squeeze_demo_plan(path: Path) -> Path:
    """Write the default demo plan: two YuMi grippers squeezing a diamond, then verified.

    Until the MIQP planner produces YuMi plans, this is the demo's certified grasp: a
    hand-made finger plan (certgrasp_ros.robot.demo_plans.squeeze_plan: each gripper closes
    its two fingers along x, the grippers approach along y), certified by the independent
    verifier and turned into a joint trajectory by the robot layer. The diamond (a square
    turned 45 degrees) is sized so that the final fingers touch its four edges off-centre,
    which is first-order form closure. Deterministic: the shipped playback recording
    (test/data/bags/default_plan_joint_states) is a mirror run of exactly this plan.
    """
    import math

    import numpy as np

    from certgrasp_ros.plan_file import save_plan
    from certgrasp_ros.robot.demo_plans import squeeze_plan
    from certgrasp_ros.robot.joint_trajectory import plan_joint_trajectory
    from certgrasp_ros.verifier import verify_plan

    radius, gap, half_opening = 0.004, (0.049, 0.045), (0.023, 0.018)  # m
    d = half_opening[1] + gap[1] - radius * math.sqrt(2.0)  # half-diagonal: final contact
    diamond = [[d, 0.0], [0.0, d], [-d, 0.0], [0.0, -d]]
    plan = squeeze_plan(finger_radius=radius, steps=5, gap=gap, half_opening=half_opening)
    cert = verify_plan([np.array(diamond)], radius, plan["waypoints"])
    if not cert.certified:
        raise NotCertifiedError(
            "the default squeeze plan is not certified: " + "; ".join(cert.reasons)
        )
    plan.update(
        {
            "object": {"name": "diamond", "pieces": [diamond]},
            "certificate": cert.to_dict(),
            "limit_orientations": [
                [math.radians(a) for a in lim] if lim else [0.0, 0.0]
                for lim in cert.to_dict()["limit_orientations_deg"]
            ],
            "solver": {
                "solver": "none",
                "status": "hand-made squeeze (robot.demo_plans)",
                "solve_time_s": 0.0,
            },
        }
    )
    plan.update(plan_joint_trajectory(plan, "yumi"))
    plan["robot"] = "yumi"
    save_plan(plan, path)
    return path


def recording_mismatch(plan, bag: Path, tolerance: float = 0.01) -> str:
    """Why a playback recording cannot serve this plan ('' if it can): the recorded state at
    the start of the command stream must be the trajectory's first point (the executor's
    start check would refuse otherwise). `plan`: a plan file or a validated trajectory."""
    import numpy as np

    from certgrasp_ros.execution import JointTrajectory, trajectory_from_plan
    from certgrasp_ros.mock_hardware import Recording
    from certgrasp_ros.plan_file import load_plan

    traj = plan if isinstance(plan, JointTrajectory) else trajectory_from_plan(load_plan(plan))
    rec = Recording.from_bag(bag)
    at_start = dict(zip(rec.names, rec.positions[rec.index_at(0.0)], strict=True))
    missing = [n for n in traj.joint_names if n not in at_start]
    if missing:
        return f"the recording {bag} has no joint '{missing[0]}'"
    deviation = np.abs(np.array([at_start[n] for n in traj.joint_names]) - traj.start)
    j = int(np.argmax(deviation))
    if deviation[j] > tolerance:
        return (
            f"the recording {bag} starts {deviation[j]:.4f} rad away from the plan's first "
            f"point at joint '{traj.joint_names[j]}'"
        )
    return ""


def shipped_bag(name: str) -> Path:
    """A shipped recording (source tree test/data/bags, or an installed share/.../bags)."""
    root = share_dir()
    for candidate in (root / "test" / "data" / "bags" / name, root / "bags" / name):
        if candidate.is_dir():
            return candidate
    return root / "test" / "data" / "bags" / name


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
        log = open(self.log_dir / f"{name}.log", "a")  # noqa: SIM115 (closed in stop)
        self._logs.append(log)
        self.procs[name] = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)

    def restart(self, name: str, params_file: Path | None, params: dict[str, str]) -> None:
        proc = self.procs.pop(name)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
        self.start(name, params_file, params)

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
    from certgrasp_ros.bags.reading import bag_summary

    stamp = time.strftime("%Y%m%d_%H%M%S", time.gmtime())
    out = Path(args.out)
    bag_out = Path(args.record_to) if args.record_to else out / f"demo_bag_{stamp}"
    if bag_out.exists():
        raise InputError(f"bag output {bag_out} already exists")
    if args.plan_file and not Path(args.plan_file).is_file():
        raise InputError(f"plan file {args.plan_file} does not exist")
    if args.q0:
        from certgrasp_ros.verifier.certificate import parse_q0_box

        parse_q0_box(args.q0, args.theta)  # a bad box exits 2 before any node starts
    squeeze = args.plan == "squeeze" and not args.plan_file
    live = args.plan == "live" and not args.plan_file
    default_plan = live and (args.object, args.steps, args.theta, args.q0) == (
        DEMO_OBJECT,
        DEMO_STEPS,
        DEMO_THETA_DEG,
        DEMO_Q0_BOX,
    )
    hardware = args.hardware
    if hardware == "auto":
        hardware = "playback" if default_plan or args.bag else "mirror"
    obj = "diamond" if squeeze else args.object if live else ""
    camera = args.camera if args.camera != "auto" else ("bag" if obj in CAMERA_BAGS else "none")
    playback_bag = Path(args.bag) if args.bag else shipped_bag(DEFAULT_BAG)
    camera_bag = (
        Path(args.camera_bag) if args.camera_bag else shipped_bag(CAMERA_BAGS.get(obj, CAMERA_BAG))
    )
    if hardware == "playback":
        bag_summary(playback_bag)  # a missing or broken recording is one clear line, now
    if camera == "bag":
        bag_summary(camera_bag)
    log_dir = out / f"demo_logs_{stamp}"
    log_dir.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    plan_file = args.plan_file
    if squeeze:
        plan_file = str(squeeze_demo_plan(out / "plans" / f"diamond_squeeze_{stamp}.json"))
    if hardware == "playback" and plan_file:
        mismatch = recording_mismatch(plan_file, playback_bag)
        if mismatch:  # the robot layer changed since the recording was made
            print(
                f"certgrasp demo: note: {mismatch}; using mirror mode. Re-record with: "
                f"certgrasp demo --hardware mirror --record-to {playback_bag} --record-topics "
                + " ".join(SHIPPED_TOPICS),
                flush=True,
            )
            hardware = "mirror"

    graph = _Graph(log_dir)
    mock = {"mode": hardware}
    if hardware == "playback":
        mock["bag"] = str(playback_bag)
    planner = {"output_dir": str(out / "plans")}
    if plan_file:
        planner["plan_file"] = str(Path(plan_file).resolve())
    if live:
        planner.update(
            {
                "object": args.object,
                "steps": str(args.steps),
                "theta_range_deg": repr(float(args.theta)),
            }
        )
        if args.q0:
            planner["q0_box"] = args.q0
    graph.start("mock_hardware", config_path("mock_hardware.params.yaml"), mock)
    graph.start("planner", config_path("planner.params.yaml"), planner)
    graph.start("executor", config_path("executor.params.yaml"), {})
    if camera == "bag":
        tracker = {"image_qos": "reliable"}
        if obj in CAMERA_BAGS:  # look for this object's tag only
            tracker["object"] = obj
        graph.start("apriltag_pose", None, tracker)
    args.hardware, args.camera = hardware, camera
    try:
        return _run(args, graph, bag_out, playback_bag, camera_bag)
    finally:
        graph.stop()


def _run(
    args: argparse.Namespace, graph: _Graph, bag_out: Path, playback_bag: Path, camera_bag: Path
) -> int:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool
    from std_srvs.srv import Trigger
    from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

    from certgrasp_ros.bags.recorder import BagRecorder
    from certgrasp_ros.nodes.node_support import LATCHED_QOS, STREAM_QOS
    from certgrasp_ros.ros_messages import status_values, to_seconds

    deadline = time.monotonic() + args.timeout
    rclpy.init(args=[])
    node = rclpy.create_node("certgrasp_demo")
    # single-threaded: half the CPU per message of rclpy's multi-threaded executor, which
    # matters for the recorder's two 250 Hz streams on a small machine
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    latest: dict[str, dict] = {}
    commands: list[tuple[int, float]] = []  # (seq, stamp s)

    def keep(key: str):
        def store(msg: DiagnosticArray) -> None:
            values = status_values(msg)
            values["message"] = msg.status[0].message if msg.status else ""
            latest[key] = values

        return store

    node.create_subscription(DiagnosticArray, "/executor/status", keep("executor"), 10)
    node.create_subscription(DiagnosticArray, "/mock_hardware/divergence", keep("divergence"), 10)
    node.create_subscription(DiagnosticArray, "/object_placement", keep("placement"), 10)
    node.create_subscription(
        Bool, "/object_in_q0", lambda m: latest.__setitem__("in_q0", {"inside": m.data}), 10
    )
    trajectories: list = []
    node.create_subscription(
        JointTrajectoryMsg, "/certified_grasp/joint_trajectory", trajectories.append, LATCHED_QOS
    )
    commands_sub = node.create_subscription(
        JointState,
        "/yumi/joint_command",
        lambda m: commands.append((int(m.header.frame_id or -1), to_seconds(m.header.stamp))),
        QoSProfile(depth=10000, reliability=STREAM_QOS.reliability),
    )
    node.create_timer(0.05, lambda: None)  # keeps the executor waking for new clients
    recorder = BagRecorder(node, bag_out, args.record_topics)
    spinner.start()

    def wait(predicate, what: str) -> None:
        while not predicate():
            if graph.dead():
                raise NotCertifiedError(f"{graph.dead()} while waiting for {what}")
            if time.monotonic() > deadline:
                raise NotCertifiedError(
                    f"demo timed out after {args.timeout:g} s waiting for {what}"
                )
            time.sleep(0.05)

    def call(name: str) -> Trigger.Response:
        client = node.create_client(Trigger, name)
        wait(lambda: client.service_is_ready(), f"the service {name}")
        future = client.call_async(Trigger.Request())
        wait(future.done, f"the answer of {name}")
        node.destroy_client(client)
        return future.result()

    try:
        hardware = args.hardware + (f" of {playback_bag}" if args.hardware == "playback" else "")
        print(f"certgrasp demo: nodes up (mock hardware: {hardware})", flush=True)
        planned = call("/plan_grasp")
        print(
            f"  /plan_grasp:    {'OK' if planned.success else 'FAILED'} - {planned.message}",
            flush=True,
        )
        if not planned.success:
            raise NotCertifiedError(planned.message.removeprefix("not certified: "))
        if args.hardware == "playback":
            _check_recording(graph, trajectories, playback_bag, latest, wait)
        if args.camera == "bag":
            _check_object_in_q0(node, camera_bag, latest, wait)
        wait(
            lambda: (
                latest.get("executor", {}).get("trajectory_loaded") == "true"
                and int(latest["executor"].get("joint_state_messages", "0")) > 0
            ),
            "the executor to hold the trajectory and joint states",
        )
        streams = [t for t in ("/yumi/joint_command", "/joint_states") if t in args.record_topics]
        # DDS matches both ends separately: wait until the executor's publisher itself sees
        # the mock hardware, this node and the recorder, or the first references are lost
        wanted = 2 + ("/yumi/joint_command" in args.record_topics)
        wait(
            lambda: (
                recorder.matched(streams)
                and commands_sub.get_publisher_count() > 0
                and int(latest["executor"].get("command_subscribers", 0)) >= wanted
            ),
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
        if "/yumi/joint_command" in args.record_topics:
            # a loaded machine delays this process's callbacks: drain before closing the bag
            sent = int(status["seq"])
            drain = time.monotonic() + 10.0
            while recorder.counts["/yumi/joint_command"] < sent and time.monotonic() < drain:
                time.sleep(0.05)
        counts = recorder.close()
        _summary(
            planned.message,
            status,
            latest.get("divergence"),
            commands,
            bag_out,
            counts,
            latest.get("placement") if args.camera == "bag" else None,
        )
        return 0 if status["state"] == "succeeded" else 1
    finally:
        recorder.close()
        executor.shutdown(timeout_sec=5.0)
        spinner.join(timeout=5.0)  # destroy only after spinning really stopped
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()


def _check_recording(graph: _Graph, trajectories: list, bag: Path, latest: dict, wait) -> None:
    """Playback serves only the plan it was recorded from: if the plan just made starts
    elsewhere, say so and swap the mock hardware for a mirroring one."""
    from certgrasp_ros.ros_messages import trajectory_from_msg

    wait(lambda: trajectories, "the latched trajectory")
    mismatch = recording_mismatch(trajectory_from_msg(trajectories[-1]), bag)
    if not mismatch:
        return
    print(
        f"  note:           {mismatch}; switching the mock hardware to mirror mode (re-record "
        f"with: certgrasp demo --hardware mirror --record-to {bag} --record-topics "
        + " ".join(SHIPPED_TOPICS)
        + ")",
        flush=True,
    )
    graph.restart("mock_hardware", config_path("mock_hardware.params.yaml"), {"mode": "mirror"})
    seen = int(latest.get("executor", {}).get("joint_state_messages", "0"))
    time.sleep(1.2)  # the recorded states go stale before the mirror's arrive
    wait(
        lambda: int(latest.get("executor", {}).get("joint_state_messages", "0")) > seen + 100,
        "joint states from the mirroring mock hardware",
    )


def _check_object_in_q0(node, camera_bag: Path, latest: dict, wait) -> None:
    """Feed apriltag_pose the camera frame (looped, like a live camera) until it says whether
    the object lies in the certified Q0: a certified grasp is executed only from inside Q0."""
    from certgrasp_ros.bags.player import BagPlayer

    latest.pop("in_q0", None)
    player = BagPlayer(node, camera_bag)
    player.start(window_s=CAMERA_WINDOW_S, loop=True)
    try:
        wait(
            lambda: "in_q0" in latest and "placement" in latest,
            "apriltag_pose to place the object against Q0",
        )
    finally:
        player.stop()
    message = latest["placement"].get("message", "")
    inside = latest["in_q0"]["inside"]
    print(f"  apriltag_pose:  {'IN Q0' if inside else 'NOT IN Q0'} - {message}", flush=True)
    if not inside:
        raise NotCertifiedError(f"the object is not in the certified Q0: {message}")


def _summary(
    plan_message: str,
    status: dict,
    divergence: dict | None,
    commands: list[tuple[int, float]],
    bag: Path,
    counts: dict[str, int],
    placement: dict | None = None,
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
    if placement and "x" in placement:
        print(
            f"  object:         {placement.get('object', '?')} at x {float(placement['x']):+.4f}"
            f" m, y {float(placement['y']):+.4f} m, theta {float(placement['theta_deg']):+.1f}"
            " deg (grasp frame): inside Q0"
        )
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
