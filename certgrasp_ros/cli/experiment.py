"""Run the paper's robot experiment on the physics twin: plan once, then place, look, grasp.

Brings the graph up as `demo` does, with the mock hardware in `twin` mode (the object on a
MuJoCo table, pushed by fingers at the forward kinematics of the streamed joints, seen by a
synthetic colour camera), plans through `/plan_grasp` (or loads --plan-file), and then per
placement: joints back to the trajectory's start (`/mock_hardware/reset`), the object put at
a pose (`/mock_hardware/set_object_pose`), apriltag_pose's verdict on the twin's camera
frames, `/execute_grasp`, the end of the stream, the object's final pose. Inside placements
come from the verifier's Q0 (within the box the camera judges against); `--outside N` adds N
just outside Q0, which the camera must call outside and the executor must refuse. Writes one
MCAP bag per placement, `summary.json` and `experiment.png` (Fig. 11 style) under -o DIR.
Exit 0 when every inside placement ended at the goal (2 mm, 1 degree) and every outside one
was refused; 1 otherwise; 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
from pathlib import Path

from certgrasp_ros.errors import InputError, NotCertifiedError

RUN_TOPICS = [
    "/joint_states",
    "/yumi/joint_command",
    "/executor/status",
    "/mock_hardware/object_pose",
    "/mock_hardware/twin",
    "/object_in_q0",
    "/object_placement",
    "/camera/camera/color/image_raw",
    "/camera/camera/color/camera_info",
    "/certified_grasp/joint_trajectory",
    "/certified_grasp/certificate",
]
TERMINAL = ("succeeded", "aborted", "cancelled")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("object", help="benchmark name (T, rpg01, ..., square) or object file")
    parser.add_argument("--robot", default="yumi", help="robot configuration (default yumi)")
    parser.add_argument(
        "--placements", type=int, default=10, help="placements inside the certified Q0 (default 10)"
    )
    parser.add_argument(
        "--outside",
        type=int,
        default=0,
        help="placements just outside Q0, which must be refused (default 0)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the placements")
    parser.add_argument(
        "--friction",
        type=float,
        default=0.0,
        help="finger-object friction in the twin (default 0, frictionless)",
    )
    parser.add_argument(
        "--theta",
        type=float,
        default=0.0,
        help="rotational range +-DEG to plan (default: the widest certified)",
    )
    parser.add_argument("--steps", type=int, default=5, help="time steps N_T (default 5)")
    parser.add_argument(
        "--q0",
        default="",
        metavar="x1,x2,y1,y2,th1,th2",
        help="box of initial poses the plan must hold (m, deg)",
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=60.0,
        help="planner time limit per range (s, default 60)",
    )
    parser.add_argument(
        "--plan-file",
        default=None,
        help="use this plan (re-verified by the planner node) instead of planning",
    )
    parser.add_argument(
        "-o", "--out", required=True, help="output directory (must be new or empty)"
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--timeout", type=float, default=900.0, help="give up after S seconds")


def _check(args: argparse.Namespace) -> Path:
    if args.placements < 0 or args.outside < 0 or args.placements + args.outside == 0:
        raise InputError("--placements and --outside must be >= 0, and not both 0")
    if not (math.isfinite(args.friction) and 0.0 <= args.friction <= 2.0):
        raise InputError(f"--friction must be in [0, 2], got {args.friction}")
    if not (math.isfinite(args.theta) and 0.0 <= args.theta <= 90.0):
        raise InputError(f"--theta must be in [0, 90] degrees (0: widest), got {args.theta}")
    if args.plan_file and not Path(args.plan_file).is_file():
        raise InputError(f"plan file {args.plan_file} does not exist")
    if args.q0:
        from certgrasp_ros.verifier.certificate import parse_q0_box

        parse_q0_box(args.q0, args.theta or None)
    from certgrasp_ros.geometry.objects import load_object
    from certgrasp_ros.paths import config_path

    load_object(args.object)  # unknown object: one line, before any node starts
    if not config_path(f"{args.robot}.yaml").is_file():
        raise InputError(f"no robot configuration config/{args.robot}.yaml")
    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(f"output directory {out} exists and is not empty")
    return out


def main(args: argparse.Namespace) -> int:
    from certgrasp_ros.graph_launcher import NodeGraph
    from certgrasp_ros.paths import config_path

    out = _check(args)
    _PROGRESS["stream"] = sys.stderr if args.json else sys.stdout
    (out / "logs").mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    planner = {
        "object": args.object,
        "steps": str(args.steps),
        "theta_range_deg": repr(float(args.theta)),
        "robot": args.robot,
        "time_limit_s": repr(float(args.time_limit)),
        "output_dir": str((out / "plans").resolve()),
    }
    if args.q0:
        planner["q0_box"] = args.q0
    if args.plan_file:
        planner["plan_file"] = str(Path(args.plan_file).resolve())
    graph = NodeGraph(out / "logs")
    graph.start(
        "mock_hardware",
        config_path("mock_hardware.params.yaml"),
        {
            "mode": "twin",
            "object": args.object,
            "friction": repr(float(args.friction)),
            "robot_config": args.robot,
        },
    )
    graph.start("planner", config_path("planner.params.yaml"), planner)
    # the twin resets the joints between runs: a held final reference would undo that
    graph.start("executor", config_path("executor.params.yaml"), {"hold_stream": "false"})
    graph.start("apriltag_pose", None, {"image_qos": "reliable", "object": args.object})
    try:
        summary = _run(args, graph, out)
    finally:
        graph.stop()
    _report(summary, out, args.json)
    inside_ok = summary["success_rate"] in (None, 1.0)
    return 0 if inside_ok and summary["outside_refused"] == summary["outside"] else 1


def _run(args: argparse.Namespace, graph, out: Path) -> dict:
    from certgrasp_ros.experiment.client import GraphClient
    from certgrasp_ros.experiment.placements import summary

    client = GraphClient("certgrasp_experiment", time.monotonic() + args.timeout, graph.dead)
    try:
        place_pub = _subscribe(client)
        _say(f"certgrasp experiment: nodes up; planning {args.object} on {args.robot}")
        plan_path, plan, placement, theta = _plan(client, args, out)
        poses = _poses(args, placement)
        runs = _placements(client, place_pub, placement, poses, out / "bags")
        result = summary(args.object, theta, args.friction, runs)
        _complete(result, args, out, plan_path, plan, placement)
        return result
    finally:
        client.close()


def _subscribe(client):
    """Keep the latest message of every topic a run reads, the latched certificate
    included; return the publisher that places the object in the twin."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Bool

    for msg_type, topic in (
        (DiagnosticArray, "/executor/status"),
        (DiagnosticArray, "/mock_hardware/twin"),
        (DiagnosticArray, "/object_placement"),
        (PoseStamped, "/mock_hardware/object_pose"),
        (Bool, "/object_in_q0"),
    ):
        client.keep(msg_type, topic)
    from certgrasp_ros.nodes.node_support import LATCHED_QOS

    client.keep(DiagnosticArray, "/certified_grasp/certificate", LATCHED_QOS)
    return client.node.create_publisher(PoseStamped, "/mock_hardware/set_object_pose", 10)


def _plan(client, args: argparse.Namespace, out: Path) -> tuple:
    """Ask the planner node for the plan and wait until the executor holds it, so the
    first run does not race the latched trajectory; (plan file, plan, placements, range
    in degrees or None for a loaded plan). NotCertifiedError when no plan certifies."""
    from certgrasp_ros.experiment.placements import PlacementPlan
    from certgrasp_ros.plan_file import load_plan

    planned = client.call("/plan_grasp")
    _say(f"  /plan_grasp: {'OK' if planned.success else 'FAILED'} - {planned.message}")
    if not planned.success:
        raise NotCertifiedError(planned.message.removeprefix("not certified: "))
    plan_path = Path(args.plan_file) if args.plan_file else _newest(out / "plans")
    plan = load_plan(plan_path)
    placement = PlacementPlan.from_plan(plan, _camera_box(client))
    client.wait(
        lambda: client.status("/executor/status").get("certificate_matched") == "true",
        "the executor to hold the certified trajectory",
        timeout=30.0,
    )
    match = re.search(r"±([0-9.]+)°", planned.message)
    theta = float(match.group(1)) if match else (args.theta or None)  # None: a loaded plan
    return plan_path, plan, placement, theta


def _poses(args: argparse.Namespace, placement) -> list:
    """The (kind, pose) placements: --placements drawn inside Q0 from --seed, then
    --outside just outside it."""
    import numpy as np

    rng = np.random.default_rng(args.seed)
    poses = (
        [("inside", q) for q in placement.inside(args.placements, rng)] if args.placements else []
    )
    poses += [("outside", q) for q in placement.outside(args.outside)]
    return poses


def _complete(
    result: dict, args: argparse.Namespace, out: Path, plan_path: Path, plan: dict, placement
) -> None:
    """Add what makes the summary reproducible (plan file, machine, command) and draw
    the figure it names."""
    from certgrasp_ros.cli.bench import machine
    from certgrasp_ros.experiment.figure import write_experiment_figure
    from certgrasp_ros.robot.config import load_robot_config

    result["plan_file"] = str(plan_path)
    result["machine"] = machine()
    result["command"] = "certgrasp experiment " + " ".join(sys.argv[2:])
    result["figure"] = str(out / "experiment.png")
    cfg = load_robot_config(args.robot)
    write_experiment_figure(
        out / "experiment.png",
        result,
        plan["object"]["pieces"],
        plan["waypoints"],
        float(plan["finger_radius"]),
        placement.goal,
        cfg.grasp_xyz[:2],
    )


def _placements(client, place_pub, placement, poses: list, bags: Path) -> list[dict]:
    """Every placement in turn, each recorded into a bag of its own."""
    from certgrasp_ros.bags.recorder import BagRecorder

    runs = []
    recorder = BagRecorder(client.node, bags / "run_00", RUN_TOPICS)
    try:
        client.wait(
            lambda: recorder.matched(RUN_TOPICS[:5]), "the recorder to connect", timeout=30.0
        )
        for i, (kind, q) in enumerate(poses):
            if i:
                recorder.split(bags / f"run_{i:02d}")
            run = _one_run(client, place_pub, placement, kind, q)
            _drain(recorder, run.pop("commands_sent", 0))
            run["bag"] = str(recorder.path)
            runs.append(run)
            _say(_run_line(i, len(poses), run))
    finally:
        recorder.close()
    return runs


def _camera_box(client):
    """The box apriltag_pose judges placements against: the published certificate's."""
    from certgrasp_ros.perception.q0_guidance import Q0Box
    from certgrasp_ros.ros_messages import CERTIFICATE_STATUS_NAME, status_values

    msg, _ = client.wait(
        lambda: client.latest.get("/certified_grasp/certificate"),
        "the published certificate",
        timeout=30.0,
    )
    return Q0Box.from_key_values(status_values(msg, CERTIFICATE_STATUS_NAME))


def _newest(directory: Path) -> Path:
    plans = sorted(directory.glob("*.json"), key=lambda p: p.stat().st_mtime)
    if not plans:
        raise NotCertifiedError(f"the planner wrote no plan file to {directory}")
    return plans[-1]


def _status(client, topic: str) -> tuple[dict, float]:
    """The latest status on `topic` (GraphClient.status) and its header stamp (s)."""
    from certgrasp_ros.ros_messages import to_seconds

    msg, _ = client.latest.get(topic, (None, 0.0))
    return client.status(topic), (to_seconds(msg.header.stamp) if msg is not None else 0.0)


def _object_pose(client) -> tuple[list[float], float] | None:
    from certgrasp_ros.nodes.mock_hardware_twin import yaw_of
    from certgrasp_ros.ros_messages import to_seconds

    msg, _ = client.latest.get("/mock_hardware/object_pose", (None, 0.0))
    if msg is None:
        return None
    pose = [msg.pose.position.x, msg.pose.position.y, yaw_of(msg.pose.orientation)]
    return pose, to_seconds(msg.header.stamp)


def _one_run(client, place_pub, placement, kind: str, q) -> dict:
    """Reset, place, look, execute, read: one placement's record."""
    from certgrasp_ros.experiment.placements import compose, score

    _reset(client)
    start = compose(placement.goal, q)
    seen = _camera_verdict(client, _place(client, place_pub, start))
    camera = "inside" if seen["in_q0"] == "true" else "outside"
    called = client.now_s()
    executed = client.call("/execute_grasp")
    run = {
        "kind": kind,
        "start": [float(v) for v in start],
        "in_q0": placement.in_q0(q),
        "camera_verdict": camera,
        "camera_message": seen.get("message", ""),
        "executed": bool(executed.success),
        "executor_message": executed.message,
    }
    if executed.success:
        run.update(_stream_end(client, called))
    final, twin = _after_run(client)
    run["final"] = [float(v) for v in final]
    run["max_penetration_mm"] = float(twin.get("max_penetration_mm", "nan"))
    if executed.success:
        run.update(score(final, placement.goal))
    else:
        run.update({"error_l1": None, "success": kind == "outside"})
    return run


def _place(client, place_pub, start) -> float:
    """Put the object at `start` in the twin and wait until the twin reports it there;
    the time it was seen there (s), so later messages can be told from earlier ones."""
    from certgrasp_ros.nodes.mock_hardware_twin import planar_pose_msg

    requested = client.now_s()
    place_pub.publish(planar_pose_msg(start, client.node.get_clock().now().to_msg()))

    def placed():
        pose = _object_pose(client)
        return (
            pose is not None
            and pose[1] > requested
            and max(abs(a - b) for a, b in zip(pose[0], start, strict=True)) < 1e-6
        )

    client.wait(placed, "the twin to place the object", timeout=30.0)
    return client.now_s()


def _camera_verdict(client, placed_at: float) -> dict:
    """apriltag_pose's status on a frame of the new placement (not of the previous one),
    once /object_in_q0, which the executor checks, has arrived too."""

    def verdict():
        values, stamp = _status(client, "/object_placement")
        return values if stamp > placed_at and "in_q0" in values else None

    seen = client.wait(verdict, "apriltag_pose's verdict on the new placement", timeout=60.0)
    client.wait(
        lambda: client.latest.get("/object_in_q0", (None, 0))[1] > 0, "/object_in_q0", timeout=10.0
    )
    return seen


def _stream_end(client, called: float) -> dict:
    """Wait for the executor's terminal state after the call at `called`; the commands
    it sent and how the stream ended."""

    def ended():
        values, stamp = _status(client, "/executor/status")
        return values if stamp > called and values.get("state") in TERMINAL else None

    status = client.wait(ended, "the end of the stream", timeout=120.0)
    done = {
        "commands_sent": int(status.get("seq", 0)),
        "execution": status["state"] + (f" ({status['reason']})" if status.get("reason") else ""),
    }
    time.sleep(0.3)  # the held reference settles the object; a fresh pose arrives
    return done


def _after_run(client) -> tuple[list[float], dict]:
    """The object's pose and the twin's status, both published after the run ended."""
    ended_at = client.now_s()
    final = client.wait(
        lambda: (p := _object_pose(client)) and p[1] > ended_at and p,
        "the object's final pose",
        timeout=10.0,
    )[0]
    twin = client.wait(
        lambda: (st := _status(client, "/mock_hardware/twin"))[1] > ended_at and st[0],
        "the twin's status after the run",
        timeout=10.0,
    )
    return final, twin


def _reset(client, timeout: float = 30.0) -> None:
    """Joints back to the trajectory's start. The latched trajectory reaches the mock and
    the planner's answer reaches this client in either order: wait for the mock to have it."""
    end = time.monotonic() + timeout
    while True:
        reset = client.call("/mock_hardware/reset")
        if reset.success:
            return
        if "no trajectory received" not in reset.message or time.monotonic() > end:
            raise NotCertifiedError(f"/mock_hardware/reset refused: {reset.message}")
        time.sleep(0.1)


def _drain(recorder, sent: int, timeout: float = 10.0) -> None:
    """A loaded machine delays this process's callbacks: the bag gets every command of the
    run (and the states that came with them) before it is closed."""
    end = time.monotonic() + timeout
    while recorder.counts.get("/yumi/joint_command", 0) < sent and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(0.2)


def _run_line(i: int, n: int, run: dict) -> str:
    x, y, th = run["start"]
    head = (
        f"  run {i + 1}/{n} {run['kind']:7s} start x {x * 1e3:+6.2f} mm y {y * 1e3:+6.2f} mm "
        f"θ {math.degrees(th):+6.2f}°: camera {run['camera_verdict']}, "
    )
    if not run["executed"]:
        return head + f"refused ({run['executor_message']})"
    return head + (
        f"{run['execution']}, error L1 {run['error_l1']:.3f} -> "
        + ("at the goal" if run["success"] else "NOT at the goal")
    )


_PROGRESS = {"stream": sys.stdout}  # stderr with --json: stdout is then the summary alone


def _say(line: str) -> None:
    print(line, file=_PROGRESS["stream"], flush=True)


def _report(summary: dict, out: Path, as_json: bool) -> None:
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if as_json:
        json.dump(summary, sys.stdout, indent=2)
        print()
        return
    inside = [r for r in summary["placements"] if r["kind"] == "inside"]
    good = sum(bool(r["success"]) for r in inside)
    median = summary["median_error_l1"]
    theta = summary["theta_deg"]
    where = f"at ±{theta:g}°" if theta else "(loaded plan)"
    print(
        f"certgrasp experiment: {summary['object']} {where}, friction "
        f"{summary['friction']:g}: {good}/{len(inside)} inside placements at the goal"
        + (f" (median L1 {median:.3f})" if median is not None else "")
        + f"; {summary['outside_refused']}/{summary['outside']} outside placements refused; "
        f"{out / 'summary.json'}, {summary['figure']}"
    )
