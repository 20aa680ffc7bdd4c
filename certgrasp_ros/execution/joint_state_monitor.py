"""The latest measured joint positions, and whether they are fresh enough to act on.

MoveIt refuses to execute when no *full* joint state arrived within 1 s; EGM ends a
session when replies stop for about 1 s. Both ideas live here: a joint counts as known only
once a message named it, and the state is "full" only when every joint the trajectory
needs is known and recent.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence

import numpy as np


class JointStateMonitor:
    """Thread-safe store of the latest position per joint with its (monotonic) arrival time."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._position: dict[str, float] = {}
        self._stamp: dict[str, float] = {}
        self.messages = 0

    def update(self, names: Sequence[str], positions: Sequence[float], now: float) -> None:
        """Record one JointState message (NaN positions are ignored: the joint is unknown)."""
        with self._lock:
            self.messages += 1
            for name, value in zip(names, positions, strict=False):
                if math.isfinite(value):
                    self._position[name] = float(value)
                    self._stamp[name] = now

    def age(self, joint_names: Sequence[str], now: float) -> float:
        """Seconds since the oldest of these joints was last measured (inf if never)."""
        with self._lock:
            stamps = [self._stamp.get(n) for n in joint_names]
        if not stamps or any(s is None for s in stamps):
            return math.inf
        return now - min(stamps)

    def missing(self, joint_names: Sequence[str]) -> list[str]:
        with self._lock:
            return [n for n in joint_names if n not in self._position]

    def positions(self, joint_names: Sequence[str]) -> np.ndarray | None:
        """Latest positions in this order, or None while any joint is unknown."""
        with self._lock:
            if any(n not in self._position for n in joint_names):
                return None
            return np.array([self._position[n] for n in joint_names])


def start_state_problem(
    joint_names: Sequence[str],
    start: np.ndarray,
    current: np.ndarray | None,
    tolerance: float,
) -> str | None:
    """MoveIt's allowed_start_tolerance check; None when the robot is at the start.

    `tolerance` <= 0 disables the check (as in MoveIt).
    """
    if tolerance <= 0.0:
        return None
    if current is None:
        return "no joint state for every trajectory joint yet"
    deviation = np.abs(np.asarray(current) - np.asarray(start))
    j = int(np.argmax(deviation))
    if deviation[j] > tolerance:
        return (
            f"start point deviates from current robot state more than {tolerance:g} "
            f"at joint '{joint_names[j]}' ({deviation[j]:.4f} rad)"
        )
    return None
