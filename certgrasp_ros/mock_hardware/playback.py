"""Playback mock hardware: recorded fake joint states replayed against a live command stream.

The recording (an MCAP rosbag2 with `/joint_states`, usually also `/yumi/joint_command`
from the same run) is aligned so that its first recorded command coincides with the first
live command; without recorded commands its first state is the alignment point. Before the
stream starts the hardware "sits" at the recorded state at the alignment point; after the
recording ends it holds the last state. Every live command is compared with the recorded
state at the same aligned time, which is the divergence this mode reports: how far what
is commanded now is from what the robot did in the recording.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from certgrasp_ros.bags.reading import BagError, read_messages


@dataclass(frozen=True)
class Recording:
    """Recorded joint states on a time axis aligned to the start of the command stream."""

    names: tuple[str, ...]
    times: np.ndarray  # (K,) s, 0 = first recorded command (or first state)
    positions: np.ndarray  # (K, n)
    velocities: np.ndarray  # (K, n), zeros if not recorded
    aligned_to: str  # "first command" or "first state"
    source: str

    @classmethod
    def from_bag(
        cls,
        path: str | Path,
        state_topic: str = "/joint_states",
        command_topic: str = "/yumi/joint_command",
    ) -> Recording:
        msgs = read_messages(path, [state_topic])
        try:
            commands = read_messages(path, [command_topic])
        except BagError:
            commands = []
        states = [(t, m) for topic, t, m in msgs if topic == state_topic and len(m.name)]
        if not states:
            raise BagError(f"bag {path} has no joint states on {state_topic}")
        names = tuple(states[0][1].name)
        index = {n: i for i, n in enumerate(names)}
        pos = np.full((len(states), len(names)), np.nan)
        vel = np.zeros((len(states), len(names)))
        for k, (_, m) in enumerate(states):
            for j, n in enumerate(m.name):
                if n in index:
                    pos[k, index[n]] = m.position[j]
                    if len(m.velocity) == len(m.name):
                        vel[k, index[n]] = m.velocity[j]
        pos = _fill_forward(pos)
        # Time axis: the publishers' header stamps when every message has one (a recorder
        # that falls behind timestamps late, and unevenly across topics), else bag time.
        stamped = [m for _, m in states] + [m for _, _, m in commands[:1]]
        use_stamps = all(_stamp_ns(m) > 0 for m in stamped)
        t_ns = np.array([_stamp_ns(m) if use_stamps else t for t, m in states], dtype=np.int64)
        t_ns, order = np.sort(t_ns), np.argsort(t_ns, kind="stable")
        pos, vel = pos[order], vel[order]
        if commands:
            first = commands[0]
            t_align = _stamp_ns(first[2]) if use_stamps else first[1]
            aligned_to = "first command"
        else:
            t_align, aligned_to = int(t_ns[0]), "first state"
        return cls(names, (t_ns - t_align) * 1e-9, pos, vel, aligned_to, str(path))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def index_at(self, t: float) -> int:
        """The last recorded state at or before aligned time t (the first one if none)."""
        return max(int(np.searchsorted(self.times, t, side="right")) - 1, 0)


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _fill_forward(pos: np.ndarray) -> np.ndarray:
    """A joint missing from some messages keeps its previous (or first known) value."""
    for j in range(pos.shape[1]):
        col = pos[:, j]
        known = np.flatnonzero(np.isfinite(col))
        if len(known) == 0:
            raise BagError(f"recorded joint {j} never has a position")
        col[: known[0]] = col[known[0]]
        for k in range(1, len(col)):
            if not math.isfinite(col[k]):
                col[k] = col[k - 1]
    return pos


class PlaybackHardware:
    """Publishes the recording, started by the first command; tracks command divergence."""

    def __init__(self, recording: Recording) -> None:
        self.recording = recording
        self._lock = threading.Lock()
        self.start_time: float | None = None
        self.commands = 0
        self.max_divergence = 0.0
        self.worst_joint = ""
        self.worst_time = 0.0
        self._sum_sq = 0.0
        self._count = 0
        self.last_divergence = 0.0
        self.unknown_joints: set[str] = set()
        self._index = {n: i for i, n in enumerate(recording.names)}

    def command(self, names: Sequence[str], positions: Sequence[float], now: float) -> None:
        with self._lock:
            if self.start_time is None:
                self.start_time = now
            self.commands += 1
            t = now - self.start_time
            recorded = self.recording.positions[self.recording.index_at(t)]
            worst, worst_name = 0.0, ""
            for n, v in zip(names, positions, strict=False):
                j = self._index.get(n)
                if j is None:
                    self.unknown_joints.add(n)
                    continue
                if not math.isfinite(v):
                    continue
                d = abs(float(v) - float(recorded[j]))
                self._sum_sq += d * d
                self._count += 1
                if d > worst:
                    worst, worst_name = d, n
            self.last_divergence = worst
            if worst > self.max_divergence:
                self.max_divergence, self.worst_joint, self.worst_time = worst, worst_name, t

    def elapsed(self, now: float) -> float | None:
        with self._lock:
            return None if self.start_time is None else now - self.start_time

    def state(self, now: float) -> tuple[list[str], list[float], list[float]]:
        t = self.elapsed(now)
        k = self.recording.index_at(0.0 if t is None else t)
        return (
            list(self.recording.names),
            self.recording.positions[k].tolist(),
            self.recording.velocities[k].tolist(),
        )

    def divergence(self) -> dict[str, object]:
        """Summary for the diagnostic topic (rad, s)."""
        with self._lock:
            rms = math.sqrt(self._sum_sq / self._count) if self._count else 0.0
            return {
                "commands": self.commands,
                "started": self.start_time is not None,
                "last_divergence_rad": float(self.last_divergence),
                "max_divergence_rad": float(self.max_divergence),
                "rms_divergence_rad": rms,
                "worst_joint": self.worst_joint,
                "worst_time_s": self.worst_time,
                "recording_duration_s": self.recording.duration,
                "aligned_to": self.recording.aligned_to,
                "unknown_joints": sorted(self.unknown_joints),
            }
