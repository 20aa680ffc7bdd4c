"""The prescribed limit-orientation schedule and the orientation slices of every step.

Conventions (t = 0..N_T-1 are waypoints, segment k goes from waypoint k to k+1):
- `free[t]`: the goal's rotation axis {(0, 0, theta) : |theta| <= free[t]} is kept free of
  the fingers at waypoint t (so Q0 spans at least +-free[0] = the requested range);
  free[N_T-1] = 0 (the final grasp touches the object at the goal).
- `cap[k]`: the loops of segment k run over theta in [-cap[k], cap[k]] and at +-cap[k] the
  loop's interior is covered by the C-obstacles (a "cap"), so the free component holding the
  goal is compact with limit orientations inside (-cap[k], cap[k]) along the whole segment.
  cap[k] > free[k], since the goal axis is free up to free[k] at the start of the segment.
The reference implementation's schedule for +-22.5° was pi/8, pi/12, pi/24, pi/48, 0, i.e.
ratios 1, 2/3, 1/3, 1/6, 0 of the range; `free` uses those ratios for N_T = 5 (linear
otherwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

REFERENCE_RATIOS = (1.0, 2.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0, 0.0)


@dataclass(frozen=True)
class Schedule:
    free: tuple[float, ...]  # rad, per waypoint
    cap: tuple[float, ...]  # rad, per segment
    loop_slices: tuple[tuple[float, ...], ...]  # rad, per segment (symmetric, incl. 0)
    free_slices: tuple[tuple[float, ...], ...]  # rad, per segment (|theta| <= free[k+1])
    start_slices: tuple[float, ...]  # rad, waypoint 0 (|theta| <= free[0])

    @property
    def steps(self) -> int:
        return len(self.free)

    def limit_orientations(self) -> list[list[float]]:
        """[theta_l, theta_u] per waypoint as the planner models them (cap bounds)."""
        out = []
        for t in range(self.steps):
            caps = [self.cap[k] for k in (t - 1, t) if 0 <= k < len(self.cap)]
            bound = min(caps) if t < self.steps - 1 else 0.0
            out.append([-bound, bound])
        return out


def _grid(limit: float, max_step: float, minimum: int = 3) -> tuple[float, ...]:
    if limit <= 0.0:
        return (0.0,)
    n = max(minimum, 2 * math.ceil(limit / max_step) + 1)
    if n % 2 == 0:
        n += 1
    return tuple(float(v) for v in np.linspace(-limit, limit, n))


def make_schedule(
    theta: float,
    steps: int,
    *,
    loop_slices: int = 5,
    free_step: float = math.radians(8.0),
    cap_factor: float = 1.0,
    cap_extra: float = math.radians(12.0),
    last_cap: float | None = None,
) -> Schedule:
    """The schedule for a requested range +-theta (rad) and N_T = steps waypoints."""
    if steps == len(REFERENCE_RATIOS):
        ratios = REFERENCE_RATIOS
    else:
        ratios = tuple(1.0 - t / (steps - 1) for t in range(steps))
    free = tuple(theta * r for r in ratios)
    cap = [cap_factor * free[k] + cap_extra for k in range(steps - 1)]
    if last_cap is not None:  # the last segment's cap sits at its start only
        cap[-1] = last_cap
    loops = []
    for c in cap:
        n = loop_slices if loop_slices % 2 else loop_slices + 1
        loops.append(tuple(float(v) for v in np.linspace(-c, c, n)))
    free_sl = tuple(_grid(free[k + 1], free_step) for k in range(steps - 1))
    return Schedule(
        free=free,
        cap=tuple(cap),
        loop_slices=tuple(loops),
        free_slices=free_sl,
        start_slices=_grid(free[0], free_step),
    )
