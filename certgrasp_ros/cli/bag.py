"""Record topics to an MCAP rosbag2, play one into the graph, or summarise one (record|play|info).

`certgrasp bag record OUT --topics /joint_states /yumi/joint_command [--duration S]`
records until Ctrl-C or S seconds; `certgrasp bag play BAG [--rate F] [--topics ...]` plays
with the recorded timing (F = speed factor); `certgrasp bag info BAG` prints what
`ros2 bag info` would. The graph is the one of ROS_DOMAIN_ID, as for any ROS 2 tool.
"""

from __future__ import annotations

import argparse
import threading
import time

from certgrasp_ros.errors import InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", parser_class=type(parser))
    sub.required = True
    rec = sub.add_parser("record", help="record topics of the live graph to OUT (MCAP)")
    rec.add_argument("out", help="output bag directory (must not exist)")
    rec.add_argument("--topics", nargs="+", required=True, help="topics to record")
    rec.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    play = sub.add_parser("play", help="publish a bag with its recorded timing")
    play.add_argument("bag", help="bag directory (or its .mcap file)")
    play.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    play.add_argument("--topics", nargs="+", default=None, help="only these topics")
    play.add_argument(
        "--latch-wait",
        type=float,
        default=1.0,
        help="seconds to stay up after the last message (latched topics stay "
        "available to late subscribers while the player lives)",
    )
    info = sub.add_parser("info", help="summarise a bag (topics, counts, QoS)")
    info.add_argument("bag", help="bag directory (or its .mcap file)")


def main(args: argparse.Namespace) -> int:
    if args.action == "info":
        return _info(args)
    if args.action == "play" and args.rate <= 0:
        raise InputError(f"--rate must be positive, got {args.rate:g}")
    if args.action == "record" and args.duration is not None and args.duration <= 0:
        raise InputError(f"--duration must be positive, got {args.duration:g}")
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init(args=[])
    node = rclpy.create_node("certgrasp_bag")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    try:
        if args.action == "record":
            return _record(node, spinner, args)
        return _play(node, spinner, args)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


def _record(node, spinner: threading.Thread, args: argparse.Namespace) -> int:
    from certgrasp_ros.bags.recorder import BagRecorder

    recorder = BagRecorder(node, args.out, args.topics)
    spinner.start()
    print(f"recording {', '.join(recorder.topics)} to {args.out} (Ctrl-C to stop)", flush=True)
    deadline = None if args.duration is None else time.monotonic() + args.duration
    try:
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        counts = recorder.close()
    print("recorded " + ", ".join(f"{t}: {n}" for t, n in counts.items()))
    return 0


def _play(node, spinner: threading.Thread, args: argparse.Namespace) -> int:
    from certgrasp_ros.bags.player import BagPlayer

    player = BagPlayer(node, args.bag, args.topics, args.rate)
    spinner.start()
    time.sleep(0.5)  # give discovery a moment so the first messages reach subscribers
    print(
        f"playing {len(player.messages)} messages ({player.duration_s:.2f} s) "
        f"at rate {args.rate:g}",
        flush=True,
    )
    count = player.play()
    time.sleep(max(args.latch_wait, 0.0))
    print(f"published {count} messages")
    return 0


def _info(args: argparse.Namespace) -> int:
    from certgrasp_ros.bags.reading import bag_summary

    s = bag_summary(args.bag)
    print(
        f"bag:      {s['path']}\nduration: {s['duration_s']:.3f} s\nmessages: {s['message_count']}"
    )
    for topic, t in sorted(s["topics"].items()):
        latched = "  (transient local)" if t["latched"] else ""
        print(f"  {topic}  {t['type']}  {t['count']}{latched}")
    return 0
