"""Mirroring mock hardware, as ros2_control's mock components do it.

A position command becomes the position state (plus `position_state_following_offset`);
velocities are finite differences of successive states; NaN commands are ignored (the
joint holds); `disable_commands` stops mirroring to emulate a lost connection or
open-loop hardware; `initial_value` per joint seeds the state.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence


class MirrorHardware:
    """Joint state that follows commands; thread-safe (commands and reads on two threads)."""

    def __init__(
        self,
        joint_names: Sequence[str] = (),
        initial: Mapping[str, float] | None = None,
        offset: float = 0.0,
        disable_commands: bool = False,
    ) -> None:
        self._lock = threading.Lock()
        self.offset = offset
        self.disable_commands = disable_commands
        self.names: list[str] = list(joint_names)
        self.position: dict[str, float] = {n: math.nan for n in self.names}
        self.position.update({n: float(v) for n, v in (initial or {}).items()})
        for n in initial or {}:
            if n not in self.names:
                self.names.append(n)
        self.velocity: dict[str, float] = {n: 0.0 for n in self.names}
        self._last_time: float | None = None
        self.commands = 0

    def seed(self, names: Sequence[str], positions: Sequence[float]) -> None:
        """Set the state of joints that have no value yet (e.g. from a trajectory's start)."""
        with self._lock:
            for n, v in zip(names, positions, strict=False):
                if n not in self.position:
                    self.names.append(n)
                    self.velocity[n] = 0.0
                if math.isnan(self.position.get(n, math.nan)) and math.isfinite(v):
                    self.position[n] = float(v)

    def reset(self, names: Sequence[str], positions: Sequence[float]) -> None:
        """Put the joints at these positions, at rest: the mock's stand-in for moving the
        robot back to a trajectory's start between runs."""
        with self._lock:
            for n, v in zip(names, positions, strict=True):
                if n not in self.position:
                    self.names.append(n)
                self.position[n] = float(v)
                self.velocity[n] = 0.0
            self._last_time = None

    def command(self, names: Sequence[str], positions: Sequence[float], now: float) -> None:
        """Apply one position command at monotonic time `now` (s)."""
        with self._lock:
            self.commands += 1
            if self.disable_commands:
                return
            dt = None if self._last_time is None else now - self._last_time
            self._last_time = now
            for n, v in zip(names, positions, strict=False):
                if not math.isfinite(v):
                    continue  # NaN: hold, as the mock components do
                if n not in self.position:
                    self.names.append(n)
                new = float(v) + self.offset
                old = self.position.get(n, math.nan)
                self.velocity[n] = (new - old) / dt if dt and dt > 0 and math.isfinite(old) else 0.0
                self.position[n] = new

    def state(self) -> tuple[list[str], list[float], list[float]]:
        """(names, positions, velocities) of every joint with a known position."""
        with self._lock:
            names = [n for n in self.names if math.isfinite(self.position.get(n, math.nan))]
            return (
                names,
                [self.position[n] for n in names],
                [self.velocity.get(n, 0.0) for n in names],
            )
