"""Open rosbag2 bags with clear errors and load their messages (plain Python, no rclpy).

A user handing a wrong path, a half-written directory or a damaged MCAP file must get one
line saying which of those it is, not a rosbags traceback.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from certgrasp_ros.errors import InputError

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


class BagError(InputError):
    """A bag that cannot be used (missing, not a rosbag2, corrupted, lacking a topic)."""


@contextmanager
def open_bag(path: str | Path) -> Iterator[Reader]:
    """An open rosbags Reader, or BagError saying what is wrong with the path."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag {path} does not exist")
    if path.is_file() and path.suffix in (".mcap", ".db3"):
        path = path.parent
    if not (path / "metadata.yaml").is_file():
        raise BagError(f"bag {path} is not a rosbag2 directory (no metadata.yaml)")
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises several types (ReaderError, yaml, KeyError, OSError)
        raise BagError(f"bag {path} cannot be opened: {exc}") from None
    try:
        yield reader
    finally:
        reader.close()


def read_messages(
    path: str | Path, topics: Sequence[str] | None = None
) -> list[tuple[str, int, object]]:
    """All (topic, t_ns, deserialized message) of the bag, in time order."""
    out = []
    with open_bag(path) as reader:
        conns = [c for c in reader.connections if not topics or c.topic in topics]
        if topics:
            missing = sorted(set(topics) - {c.topic for c in conns})
            if missing:
                have = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
                raise BagError(f"bag {path} has no topic {missing[0]} (it has: {have})")
        try:
            for conn, t_ns, raw in reader.messages(connections=conns):
                out.append((conn.topic, t_ns, TYPESTORE.deserialize_cdr(raw, conn.msgtype)))
        except Exception as exc:  # truncated chunk, bad CRC, undecodable CDR
            raise BagError(f"bag {path} is corrupted: {exc}") from None
    return out


def bag_summary(path: str | Path) -> dict:
    """What `ros2 bag info` shows: duration, start, count and per-topic type/count/QoS."""
    with open_bag(path) as reader:
        topics = {}
        for conn in reader.connections:
            entry = topics.setdefault(
                conn.topic, {"type": conn.msgtype, "count": 0, "latched": False}
            )
            entry["count"] += conn.msgcount
            qos = getattr(conn.ext, "offered_qos_profiles", []) or []
            entry["latched"] |= any(q.durability.name == "TRANSIENT_LOCAL" for q in qos)
        return {
            "path": str(Path(path)),
            "duration_s": reader.duration * 1e-9,
            "start_ns": reader.start_time if reader.message_count else 0,
            "message_count": reader.message_count,
            "topics": topics,
        }
