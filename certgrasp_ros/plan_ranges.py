"""Which rotation ranges one plan request tries: the one asked for, or the widest that works.

The paper's ±22.5° is more than some object and gripper pairs allow (the T with YuMi's
50 mm stroke: every MIP infeasible at ±22.5° and ±17.5°, certified at ±12.5°). A user who
names no range wants a plan, told which range it certifies and why the wider ones failed;
a user who names one gets that range or its reason. `certgrasp plan` and the planner node
share this so the two answer the same request the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from certgrasp_ros.errors import InputError

# Tried in turn when no range is named (deg): the paper's robot range first, then 5° less
# each time. Each gets the request's whole time limit.
WIDEST_FIRST = (22.5, 17.5, 12.5, 7.5)


def ranges_to_try(theta_deg: float | None, q0_box: tuple[float, ...] | None = None
                  ) -> list[float]:
    """[theta_deg] when a range is named; else WIDEST_FIRST without the ranges narrower than
    the box's θ extent, which could not hold the box (InputError if none is left)."""
    if theta_deg is not None:
        return [theta_deg]
    ranges = [t for t in WIDEST_FIRST if q0_box is None or (-t <= q0_box[4] and q0_box[5] <= t)]
    if not ranges:
        raise InputError(f"the Q0 box's θ range [{q0_box[4]:g}, {q0_box[5]:g}]° is wider than "
                         f"±{WIDEST_FIRST[0]:g}°, the widest range tried; name a range")
    return ranges


@dataclass
class RangeOutcome:
    """One range's answer: certified means usable (a robot plan also needs its trajectory)."""

    certified: bool
    reason: str
    posed_a_mip: bool  # False: refused before any MIP (a narrower range asks the same)
    payload: object = None  # whatever the caller needs back (planner result, plan dict)
    # set by plan_widest: the range this answer is for, and the wider ones that failed
    theta_deg: float | None = None
    wider_failures: list[dict] = field(default_factory=list)  # [{"theta_deg", "reason"}]


def plan_widest(plan_range: Callable[[float], RangeOutcome], ranges: list[float]
                ) -> RangeOutcome:
    """The first range in `ranges` whose plan is certified, else the last one tried; its
    `wider_failures` lists the ranges tried before it and why they failed."""
    failures: list[dict] = []
    for theta in ranges:
        outcome = plan_range(theta)
        if outcome.certified or not outcome.posed_a_mip or theta == ranges[-1]:
            outcome.theta_deg, outcome.wider_failures = theta, failures
            return outcome
        failures.append({"theta_deg": theta, "reason": outcome.reason})
    raise ValueError("no range to try")
