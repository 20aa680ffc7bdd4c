"""Record topics to an MCAP rosbag2, play one into the graph, or summarise one (record|play|info).

`certgrasp bag record OUT --topics /joint_states /yumi/joint_command [--duration S]`
records until Ctrl-C or S seconds; `certgrasp bag play BAG [--rate F] [--topics ...]` plays
with the recorded timing (F = speed factor); `certgrasp bag info BAG` prints what
`ros2 bag info` would. The graph is the one of ROS_DOMAIN_ID, as for any ROS 2 tool.
"""

from __future__ import annotations

import argparse
import math
import signal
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
    if args.action == "play":
        if not (math.isfinite(args.rate) and args.rate > 0):
            raise InputError(f"--rate must be a positive number, got {args.rate:g}")
        if not (math.isfinite(args.latch_wait) and args.latch_wait >= 0):
            raise InputError(f"--latch-wait must be a number >= 0, got {args.latch_wait:g}")
    if args.action == "record":
        if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
            raise InputError(f"--duration must be a positive number, got {args.duration:g}")
        from certgrasp_ros.file_io import check_new_directory

        check_new_directory(args.out, "bag output")
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    # Ctrl-C and SIGTERM are a KeyboardInterrupt in the main thread only, which stops
    # recording and finishes the bag: rclpy's own handler would shut the context down
    # under the spinning thread first (a thread traceback, a bag without metadata)
    previous = _stop_on_signals()
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("certgrasp_bag")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        # spin_once with a timeout: the loop sees `stop` and returns, so the thread is
        # joined before the node and the context go (a thread still in the wait set at
        # interpreter exit aborts the process: "terminate called without an active
        # exception", exit code 134)
        try:
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass

    spinner = threading.Thread(target=spin, name="certgrasp_bag_spin")
    try:
        if args.action == "record":
            return _record(node, spinner, args)
        return _play(node, spinner, args)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        stop.set()
        if spinner.is_alive():
            spinner.join()
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _stop_on_signals() -> dict:
    """SIGINT and SIGTERM raise KeyboardInterrupt (also when the shell started us with
    SIGINT ignored, as it does for `cmd &` in a script); returns the handlers replaced."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        return {}
    return {signum: signal.signal(signum, interrupt) for signum in (signal.SIGINT, signal.SIGTERM)}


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
