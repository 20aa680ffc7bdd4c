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
import time
from dataclasses import dataclass
from pathlib import Path

from certgrasp_ros.cli.demo_summary import print_summary
from certgrasp_ros.errors import InputError, NotCertifiedError
from certgrasp_ros.experiment.client import GraphClient
from certgrasp_ros.graph_launcher import NodeGraph
from certgrasp_ros.paths import config_path, share_dir

# The docstring above is the verb's --help. The node processes are graph_launcher's, the ROS
# side (subscriptions, service calls, waits) experiment.client's, the closing lines
# demo_summary's; this module decides what to run and checks the recording and the object
# against the plan.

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
    _plan_arguments(parser)
    _hardware_arguments(parser)
    parser.add_argument("--out", default="out", help="directory for the bag, plans and node logs")
    parser.add_argument(
        "--record-to", default=None, help="bag path (default: <out>/demo_bag_<UTC time>)"
    )
    parser.add_argument(
        "--record-topics", nargs="+", default=RECORD_TOPICS, help="topics recorded to the bag"
    )
    parser.add_argument("--timeout", type=float, default=300.0, help="give up after S seconds")


def _plan_arguments(parser: argparse.ArgumentParser) -> None:
    """Which certified grasp the planner node serves."""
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


def _hardware_arguments(parser: argparse.ArgumentParser) -> None:
    """What stands in for the robot and the camera."""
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


@dataclass
class _Setup:
    """One demo run as resolved from its arguments, before any node starts."""

    stamp: str  # UTC time of the run: names its bag, logs and squeeze plan
    out: Path
    bag_out: Path
    live: bool  # the planner node plans (not a plan file, not the squeeze)
    squeeze: bool  # the demo writes the squeeze plan and the planner node loads it
    obj: str  # the object planned for ('' for a plan file): picks the camera recording
    hardware: str  # mock hardware mode: playback or mirror
    camera: str  # bag (apriltag_pose on a camera recording) or none
    playback_bag: Path
    camera_bag: Path
    plan_file: str | None  # the plan the planner node loads (None: it plans)


def _resolve(args: argparse.Namespace) -> _Setup:
    """Check the arguments and resolve the 'auto' choices: bad input is one clear line
    (InputError, exit 2) before any node starts."""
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
    return _Setup(
        stamp=stamp,
        out=out,
        bag_out=bag_out,
        live=live,
        squeeze=squeeze,
        obj=obj,
        hardware=hardware,
        camera=camera,
        playback_bag=playback_bag,
        camera_bag=camera_bag,
        plan_file=args.plan_file,
    )


def main(args: argparse.Namespace) -> int:
    setup = _resolve(args)
    log_dir = setup.out / f"demo_logs_{setup.stamp}"
    log_dir.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if setup.squeeze:
        path = setup.out / "plans" / f"diamond_squeeze_{setup.stamp}.json"
        setup.plan_file = str(squeeze_demo_plan(path))
    if setup.hardware == "playback" and setup.plan_file:
        mismatch = recording_mismatch(setup.plan_file, setup.playback_bag)
        if mismatch:  # the robot layer changed since the recording was made
            print(
                f"certgrasp demo: note: {mismatch}; using mirror mode. Re-record with: "
                f"certgrasp demo --hardware mirror --record-to {setup.playback_bag} "
                "--record-topics " + " ".join(SHIPPED_TOPICS),
                flush=True,
            )
            setup.hardware = "mirror"
    graph = NodeGraph(log_dir)
    try:
        _start_nodes(graph, args, setup)
        return _run(args, graph, setup)
    finally:
        graph.stop()


def _start_nodes(graph: NodeGraph, args: argparse.Namespace, setup: _Setup) -> None:
    """Mock hardware, planner, executor and (with the camera step) apriltag_pose."""
    mock = {"mode": setup.hardware}
    if setup.hardware == "playback":
        mock["bag"] = str(setup.playback_bag)
    planner = {"output_dir": str(setup.out / "plans")}
    if setup.plan_file:
        planner["plan_file"] = str(Path(setup.plan_file).resolve())
    if setup.live:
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
    if setup.camera == "bag":
        tracker = {"image_qos": "reliable"}
        if setup.obj in CAMERA_BAGS:  # look for this object's tag only
            tracker["object"] = setup.obj
        graph.start("apriltag_pose", None, tracker)


def _run(args: argparse.Namespace, graph: NodeGraph, setup: _Setup) -> int:
    """Plan, check, execute and record on the running graph; the exit code."""
    from certgrasp_ros.bags.recorder import BagRecorder

    client = GraphClient(
        "certgrasp_demo",
        time.monotonic() + args.timeout,
        graph.dead,
        timed_out=f"demo timed out after {args.timeout:g} s",
    )
    recorder = None
    try:
        commands, commands_sub = _subscribe(client)
        recorder = BagRecorder(client.node, setup.bag_out, args.record_topics)
        hardware = setup.hardware
        if hardware == "playback":
            hardware += f" of {setup.playback_bag}"
        print(f"certgrasp demo: nodes up (mock hardware: {hardware})", flush=True)
        planned = client.call("/plan_grasp")
        print(
            f"  /plan_grasp:    {'OK' if planned.success else 'FAILED'} - {planned.message}",
            flush=True,
        )
        if not planned.success:
            raise NotCertifiedError(planned.message.removeprefix("not certified: "))
        if setup.hardware == "playback":
            _check_recording(client, graph, setup.playback_bag)
        if setup.camera == "bag":
            _check_object_in_q0(client, setup.camera_bag)
        _connect_streams(client, recorder, commands_sub, args.record_topics)
        status = _execute(client, recorder, args.record_topics)
        counts = recorder.close()
        print_summary(
            planned.message,
            status,
            client.status("/mock_hardware/divergence"),
            commands,
            setup.bag_out,
            counts,
            client.status("/object_placement") if setup.camera == "bag" else None,
        )
        return 0 if status["state"] == "succeeded" else 1
    finally:
        if recorder is not None:
            recorder.close()
        client.close()


def _subscribe(client: GraphClient) -> tuple[list[tuple[int, float]], object]:
    """Keep the statuses, the latched trajectory and the placement verdict; collect every
    command as (seq, stamp s). The list and the command subscription (its publisher count
    says whether the executor's stream reaches this client)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool
    from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

    from certgrasp_ros.nodes.node_support import LATCHED_QOS, STREAM_QOS
    from certgrasp_ros.ros_messages import to_seconds

    for topic in ("/executor/status", "/mock_hardware/divergence", "/object_placement"):
        client.keep(DiagnosticArray, topic)
    client.keep(Bool, "/object_in_q0")
    client.keep(JointTrajectoryMsg, "/certified_grasp/joint_trajectory", LATCHED_QOS)
    commands: list[tuple[int, float]] = []
    subscription = client.node.create_subscription(
        JointState,
        "/yumi/joint_command",
        lambda m: commands.append((int(m.header.frame_id or -1), to_seconds(m.header.stamp))),
        QoSProfile(depth=10000, reliability=STREAM_QOS.reliability),
    )
    return commands, subscription


def _connect_streams(client: GraphClient, recorder, commands_sub, record_topics: list[str]) -> None:
    """Wait until the executor holds the trajectory and joint states, and its command
    stream reaches this client and the recorder."""

    def ready() -> bool:
        status = client.status("/executor/status")
        return (
            status.get("trajectory_loaded") == "true"
            and int(status.get("joint_state_messages", "0")) > 0
        )

    client.wait(ready, "the executor to hold the trajectory and joint states")
    streams = [t for t in ("/yumi/joint_command", "/joint_states") if t in record_topics]
    # DDS matches both ends separately: wait until the executor's publisher itself sees
    # the mock hardware, this node and the recorder, or the first references are lost
    wanted = 2 + ("/yumi/joint_command" in record_topics)
    client.wait(
        lambda: (
            recorder.matched(streams)
            and commands_sub.get_publisher_count() > 0
            and int(client.status("/executor/status").get("command_subscribers", 0)) >= wanted
        ),
        "the recorder to connect to the command stream",
    )


def _execute(client: GraphClient, recorder, record_topics: list[str]) -> dict:
    """Call /execute_grasp and wait for the end of the stream; the executor's last status."""
    executed = client.call("/execute_grasp")
    print(
        f"  /execute_grasp: {'OK' if executed.success else 'REFUSED'} - {executed.message}",
        flush=True,
    )
    if not executed.success:
        raise NotCertifiedError(f"execution refused: {executed.message}")
    client.wait(
        lambda: (
            client.status("/executor/status").get("state") in ("succeeded", "aborted", "cancelled")
        ),
        "the end of the stream",
    )
    time.sleep(0.6)  # let the last states and a divergence report reach the bag
    status = client.status("/executor/status")
    if "/yumi/joint_command" in record_topics:
        # a loaded machine delays this process's callbacks: drain before closing the bag
        sent = int(status["seq"])
        drain = time.monotonic() + 10.0
        while recorder.counts["/yumi/joint_command"] < sent and time.monotonic() < drain:
            time.sleep(0.05)
    return status


def _check_recording(client: GraphClient, graph: NodeGraph, bag: Path) -> None:
    """Playback serves only the plan it was recorded from: if the plan just made starts
    elsewhere, say so and swap the mock hardware for a mirroring one."""
    from certgrasp_ros.ros_messages import trajectory_from_msg

    trajectory, _ = client.wait(
        lambda: client.latest.get("/certified_grasp/joint_trajectory"), "the latched trajectory"
    )
    mismatch = recording_mismatch(trajectory_from_msg(trajectory), bag)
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

    def joint_states() -> int:
        return int(client.status("/executor/status").get("joint_state_messages", "0"))

    seen = joint_states()
    time.sleep(1.2)  # the recorded states go stale before the mirror's arrive
    client.wait(
        lambda: joint_states() > seen + 100, "joint states from the mirroring mock hardware"
    )


def _check_object_in_q0(client: GraphClient, camera_bag: Path) -> None:
    """Feed apriltag_pose the camera frame (looped, like a live camera) until it says whether
    the object lies in the certified Q0: a certified grasp is executed only from inside Q0."""
    from certgrasp_ros.bags.player import BagPlayer

    client.latest.pop("/object_in_q0", None)
    player = BagPlayer(client.node, camera_bag)
    player.start(window_s=CAMERA_WINDOW_S, loop=True)
    try:
        client.wait(
            lambda: "/object_in_q0" in client.latest and "/object_placement" in client.latest,
            "apriltag_pose to place the object against Q0",
        )
    finally:
        player.stop()
    message = client.status("/object_placement").get("message", "")
    inside = client.latest["/object_in_q0"][0].data
    print(f"  apriltag_pose:  {'IN Q0' if inside else 'NOT IN Q0'} - {message}", flush=True)
    if not inside:
        raise NotCertifiedError(f"the object is not in the certified Q0: {message}")
