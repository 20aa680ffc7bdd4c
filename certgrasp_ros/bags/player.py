"""Play a rosbag2 into a live graph with its recorded timing (`certgrasp bag play`, tests).

Messages are published as the recorded CDR bytes, at recorded offsets divided by `rate`,
on publishers with the recorded QoS (transient local topics stay latched). The first
message goes out at once; timing is kept on absolute monotonic deadlines so a long bag
does not drift.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from pathlib import Path

from rclpy.node import Node

from certgrasp_ros.bags.qos import rclpy_qos
from certgrasp_ros.bags.reading import BagError, open_bag
from certgrasp_ros.bags.recorder import message_class


class BagPlayer:
    """Loads a bag (all or some topics) and publishes it through `node`."""

    def __init__(
        self, node: Node, path: str | Path, topics: Sequence[str] | None = None, rate: float = 1.0
    ) -> None:
        if rate <= 0:
            raise BagError(f"play rate must be positive, got {rate:g}")
        self.node, self.path, self.rate = node, Path(path), rate
        self.published = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        with open_bag(self.path) as reader:
            conns = [c for c in reader.connections if not topics or c.topic in topics]
            if topics:
                missing = sorted(set(topics) - {c.topic for c in reader.connections})
                if missing:
                    raise BagError(f"bag {self.path} has no topic {missing[0]}")
            self.publishers = {}
            for c in conns:
                if c.topic not in self.publishers:
                    qos = rclpy_qos(list(getattr(c.ext, "offered_qos_profiles", []) or []))
                    self.publishers[c.topic] = node.create_publisher(
                        message_class(c.msgtype), c.topic, qos
                    )
            try:
                self.messages = [
                    (c.topic, t, bytes(raw)) for c, t, raw in reader.messages(connections=conns)
                ]
            except Exception as exc:  # truncated chunk, bad CRC
                raise BagError(f"bag {self.path} is corrupted: {exc}") from None
        self.duration_s = (
            (self.messages[-1][1] - self.messages[0][1]) * 1e-9 if self.messages else 0.0
        )

    def play(self, window_s: float | None = None, loop: bool = False) -> int:
        """Publish with the recorded timing (blocking); returns messages published.

        `window_s`: only the messages of the first window_s seconds of the bag (like
        `ros2 bag play --playback-duration`); `loop`: repeat (one cycle = the window, or the
        bag's duration) until `stop()`.
        """
        if not self.messages:
            return 0
        t0_bag = self.messages[0][1]
        span = self.duration_s if window_s is None else window_s
        chosen = [m for m in self.messages if window_s is None or (m[1] - t0_bag) * 1e-9 < window_s]
        t0 = time.monotonic()
        cycle = 0
        while True:
            for topic, t_ns, raw in chosen:
                due = t0 + (cycle * span + (t_ns - t0_bag) * 1e-9) / self.rate
                while (wait := due - time.monotonic()) > 0:
                    if self._stop.wait(min(wait, 0.1)):
                        return self.published
                if self._stop.is_set():
                    return self.published
                self.publishers[topic].publish(raw)
                self.published += 1
            cycle += 1
            if not loop or span <= 0:
                return self.published

    def start(self, window_s: float | None = None, loop: bool = False) -> None:
        """Play in a background thread."""
        self._thread = threading.Thread(
            target=self.play, args=(window_s, loop), daemon=True, name="bag_player"
        )
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def wait(self, timeout: float | None = None) -> bool:
        if self._thread is None:
            return True
        self._thread.join(timeout)
        return not self._thread.is_alive()
