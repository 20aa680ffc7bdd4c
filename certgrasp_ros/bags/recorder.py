"""Record topics of a live graph into an MCAP rosbag2 (`certgrasp bag record`, the demo).

Subscriptions are raw (the CDR bytes go to the bag untouched, no deserialize/serialize
round trip at 250 Hz). A topic is subscribed once a publisher for it is discovered, with a
QoS compatible with every publisher: transient local if one is latched (so the latched plan
is in the bag even if it was published before recording began), best effort only if all
publishers are. The offered QoS is stored so that playback re-latches latched topics.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Sequence
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import StoragePlugin, Writer

from certgrasp_ros.bags.qos import bag_qos
from certgrasp_ros.bags.reading import TYPESTORE, BagError


def message_class(msgtype: str) -> type:
    """'sensor_msgs/msg/JointState' -> the rclpy message class."""
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


class BagRecorder:
    """Writes every message of `topics` seen by `node` to `path` until `close()`."""

    def __init__(self, node: Node, path: str | Path, topics: Sequence[str]) -> None:
        self.node = node
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"bag output {self.path} already exists (rosbag2 refuses to overwrite)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.topics = [t if t.startswith("/") else "/" + t for t in topics]
        self.counts = dict.fromkeys(self.topics, 0)
        self._lock = threading.Lock()
        # discovery runs from the timer and once here: with the node already spinning in
        # another thread both can meet a new topic at the same moment
        self._discovery = threading.Lock()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections: dict[str, object] = {}
        self._specs: dict[str, tuple[str, object]] = {}  # topic -> (msgtype, offered QoS)
        self._latched: dict[str, bytes] = {}  # the last message of each latched topic
        self._subscriptions: dict[str, object] = {}
        self._closed = False
        self._timer = node.create_timer(0.05, self._discover)
        self._discover()

    def _discover(self) -> None:
        with self._discovery:
            self._discover_new()

    def _discover_new(self) -> None:
        types = dict(self.node.get_topic_names_and_types())
        for topic in self.topics:
            if topic in self._connections or topic not in types:
                continue
            publishers = self.node.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            msgtype = types[topic][0]
            latched = any(
                p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers
            )
            reliable = all(
                p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers
            )
            with self._lock:
                if self._closed:
                    return
                self._specs[topic] = (msgtype, bag_qos(latched, reliable, 1 if latched else 10))
                self._connections[topic] = self._connect(topic)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=1 if latched else 10000,  # deep: a recorder lagging for a while loses nothing
                reliability=ReliabilityPolicy.RELIABLE
                if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if latched
                else DurabilityPolicy.VOLATILE,
            )
            self._subscriptions[topic] = self.node.create_subscription(
                message_class(msgtype),
                topic,
                lambda raw, t=topic: self._write(t, raw),
                qos,
                raw=True,
            )

    def _connect(self, topic: str):
        msgtype, qos = self._specs[topic]
        return self._writer.add_connection(
            topic,
            msgtype,
            typestore=TYPESTORE,
            serialization_format="cdr",
            offered_qos_profiles=[qos],
        )

    def split(self, path: str | Path) -> dict[str, int]:
        """Finish this bag and go on recording into a new one at `path`, with the same
        subscriptions (destroying subscriptions while another thread spins the node is a
        race in rclpy). Latched topics start the new bag with their last message, as a
        recorder started now would get them. Returns the finished bag's counts."""
        path = Path(path)
        if path.exists():
            raise BagError(f"bag output {path} already exists (rosbag2 refuses to overwrite)")
        path.parent.mkdir(parents=True, exist_ok=True)
        with self._lock:
            if self._closed:
                raise BagError("the recorder is closed")
            self._writer.close()
            done = dict(self.counts)
            self.path, self.counts = path, dict.fromkeys(self.topics, 0)
            self._writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
            self._connections = {t: self._connect(t) for t in self._specs}
            t_ns = self.node.get_clock().now().nanoseconds
            for topic, raw in self._latched.items():
                self._writer.write(self._connections[topic], t_ns, raw)
                self.counts[topic] += 1
        return done

    def matched(self, topics: Sequence[str]) -> bool:
        """True once these topics are subscribed and connected to a publisher (DDS matching
        takes a moment after discovery: messages published before it are not recorded)."""
        subs = [self._subscriptions.get(t if t.startswith("/") else "/" + t) for t in topics]
        return all(s is not None and s.get_publisher_count() > 0 for s in subs)

    def _write(self, topic: str, raw: bytes) -> None:
        t_ns = self.node.get_clock().now().nanoseconds
        with self._lock:
            if self._closed:
                return
            self._writer.write(self._connections[topic], t_ns, raw)
            self.counts[topic] += 1
            if self._specs[topic][1].durability == QosDurability.TRANSIENT_LOCAL:
                self._latched[topic] = raw

    def close(self) -> dict[str, int]:
        """Finish the bag (writes metadata.yaml); returns messages written per topic."""
        with self._lock:
            if self._closed:
                return dict(self.counts)
            self._closed = True
            self._writer.close()
        self.node.destroy_timer(self._timer)
        for sub in self._subscriptions.values():
            self.node.destroy_subscription(sub)
        return dict(self.counts)
