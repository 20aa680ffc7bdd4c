"""PlanOptions: one planning request's settings, shared by the plan loop (solve.py), the level
policy (levels.py) and each attempt (attempt.py)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field


@dataclass
class PlanOptions:
    fingers: int = 4
    steps: int = 5
    theta: float = math.radians(22.5)  # rad, requested +- range
    finger_radius: float | None = None  # m; None: the object's, else DEFAULT_FINGER_RADIUS
    solver: str = "highs"
    time_limit: float = 60.0  # s, whole planning call
    max_candidates: int = 12
    # The paper's robust inner box Q0 (x1, x2, y1, y2 in m, th1, th2 in deg: the verifier's
    # and `--q0`'s units) the plan must certify: modelled in the MIP, and the verifier's Q0
    # must contain it.
    q0_box: tuple[float, ...] | None = None
    gripper_constraints: object | None = None  # planner.gripper_constraints.GripperConstraints
    verify: bool = True
    verify_options: dict = field(default_factory=dict)
    workers: int = field(default_factory=lambda: available_cores())  # attempts at once


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity, which a container or `taskset`
    narrows), the planner's default number of attempts at once."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # no affinity on this platform
        return max(1, os.cpu_count() or 1)
