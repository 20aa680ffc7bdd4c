"""Translate QoS between rclpy and the rosbag2 metadata (`rosbags.interfaces.Qos`)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

_INFINITE = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)  # rosbag2's "infinite" duration


def bag_qos(transient_local: bool, reliable: bool = True, depth: int = 10) -> Qos:
    """The offered QoS stored for a recorded topic."""
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    )


def rclpy_qos(profiles: list[Qos]) -> QoSProfile:
    """Publisher QoS for playback: latched if any recorded publisher was transient local."""
    transient = any(p.durability == QosDurability.TRANSIENT_LOCAL for p in profiles)
    best_effort = bool(profiles) and all(
        p.reliability == QosReliability.BEST_EFFORT for p in profiles
    )
    depth = max([p.depth for p in profiles if p.depth > 0] or [10])
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1 if transient else depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )
