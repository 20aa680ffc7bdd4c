"""Plan a certified grasp: the plan loop over final-grasp candidates -> MILP (HiGHS) -> QP
polish -> independent verifier.

The loop asks the level policy (levels.py) for the attempts, runs them through the scheduler
(scheduler.py), each one an attempt of attempt.py, and picks the answer. Nothing is called
certified unless `certgrasp_ros.verifier.verify_plan` says so; when the verifier rejects a
plan, the next final-grasp candidate is tried within the time limit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.geometry.objects import MAX_FINGER_RADIUS
from certgrasp_ros.planner.attempt import Attempt, run_attempt
from certgrasp_ros.planner.candidates import grasp_candidates
from certgrasp_ros.planner.levels import Lanes, attempt_args, attempt_lanes
from certgrasp_ros.planner.object_model import CM, build_object_model
from certgrasp_ros.planner.options import PlanOptions
from certgrasp_ros.planner.program import SOLVERS
from certgrasp_ros.planner.scheduler import completed_attempts
from certgrasp_ros.q0_box import check_q0_box

DEFAULT_FINGER_RADIUS = 0.004  # m: YuMi's thin cylindrical fingers (8 mm diameter)
MIN_FINGERS = 4
# Loop orders are enumerated over all (N-1)! cyclic orders: 5040 for 8 fingers (under 2 s
# for the T), 40 k for 9 and 40 M for 12, which would run for hours before any MIP.
MAX_FINGERS = 8
# Past the time limit, attempts still running in the workers get this long to finish (their
# MILP is limited to their share; the polish and the verifier take seconds), then they
# are stopped.
OVERRUN_GRACE = 5.0
# Each worker is a process with its own solver and verifier (about 200 MB): far more than
# the attempts a plan has in flight is memory spent for nothing.
MAX_WORKERS = 64

__all__ = [
    "DEFAULT_FINGER_RADIUS",
    "MAX_FINGERS",
    "MIN_FINGERS",
    "OVERRUN_GRACE",
    "Attempt",
    "PlanOptions",
    "PlanResult",
    "check_request",
    "plan_grasp",
]


@dataclass
class PlanResult:
    certified: bool
    waypoints: np.ndarray | None  # (N_T, N, 2) m, goal frame
    limit_orientations: list[list[float]]
    certificate: dict | None
    solver: dict
    attempts: list[Attempt]
    reason: str
    time_to_certified_s: float | None
    total_time_s: float
    finger_radius: float
    # seconds before the first attempt: "final_grasps" (candidates and the grippers'
    # filter), "lanes" (loop orders and ranking); each attempt has its own stages
    prep: dict[str, float] = field(default_factory=dict)

    def plan_dict(self, obj) -> dict:
        """The plan file (plan_file.py) for this result."""
        return {
            "format": "certgrasp-plan/1",
            "object": obj.to_dict(),
            "finger_radius": self.finger_radius,
            "goal": [0.0, 0.0, 0.0],
            "waypoints": self.waypoints.tolist() if self.waypoints is not None else [],
            "limit_orientations": self.limit_orientations,
            "certificate": self.certificate or {"certified": False, "reasons": [self.reason]},
            "solver": self.solver,
        }


def check_request(obj, options: PlanOptions) -> float:
    """Validate the request; returns the finger radius (m)."""
    if options.fingers < 1:
        raise InputError(f"--fingers must be a positive integer (got {options.fingers})")
    if options.fingers < MIN_FINGERS:
        raise InputError(
            "first-order form closure in the plane needs at least 4 fingers "
            f"(asked for {options.fingers})"
        )
    if options.fingers > MAX_FINGERS:
        raise InputError(
            f"--fingers must be at most {MAX_FINGERS} (got {options.fingers}): "
            "the caging-loop orders are enumerated outside the MIP"
        )
    if not 1 <= options.workers <= MAX_WORKERS:
        raise InputError(f"--workers must be in [1, {MAX_WORKERS}] (got {options.workers})")
    if options.steps < 3:
        raise InputError(f"--steps must be >= 3 (got {options.steps})")
    if not (0.0 < options.theta < math.radians(60.0)):
        raise InputError("--theta must be in (0, 60) degrees")
    if options.solver not in SOLVERS:
        raise InputError(f"--solver must be one of {', '.join(SOLVERS)}")
    if not (options.time_limit > 0):
        raise InputError("--time-limit must be > 0 s")
    if options.q0_box is not None:
        check_q0_box(options.q0_box, math.degrees(options.theta))
    radius = options.finger_radius
    if radius is None:
        radius = obj.finger_radius if obj.finger_radius is not None else DEFAULT_FINGER_RADIUS
    if not (math.isfinite(radius) and 0.0 <= radius <= MAX_FINGER_RADIUS):
        raise InputError(
            f"--finger-radius {radius} must be in [0, {MAX_FINGER_RADIUS:g}] m (units are metres)"
        )
    return float(radius)


def plan_grasp(obj, options: PlanOptions) -> PlanResult:
    """Plan, polish and verify; the first verified candidate wins."""
    t_start = time.perf_counter()
    try:
        radius = check_request(obj, options)
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        return _failed(str(exc), [], t_start, options, None)
    om = build_object_model(obj, radius)
    candidates = _final_grasps(om, options, radius, t_start)
    prep = {"final_grasps": time.perf_counter() - t_start}
    if isinstance(candidates, str):
        res = _failed(candidates, [], t_start, options, radius)
    else:
        lanes = attempt_lanes(om, candidates, options, t_start)
        prep["lanes"] = time.perf_counter() - t_start - prep["final_grasps"]
        jobs = Lanes(
            lanes,
            lambda cand, loop, level, variant: attempt_args(
                obj, om, cand, loop, level, variant, options, radius, t_start
            ),
        )
        res = _run_lanes(jobs, options, t_start, radius)
    res.prep = prep
    return res


def _final_grasps(om, options: PlanOptions, radius: float, t_start: float) -> list | str:
    """The form-closure grasps to plan towards (those the robot's grippers can hold, with a
    robot), or why there are none: the reason names which filter left nothing."""
    gap = 2.0 * radius * CM + 0.2
    candidates = grasp_candidates(
        om.facets, options.fingers, gap, deadline=t_start + options.time_limit
    )
    if options.gripper_constraints is not None and candidates:
        from certgrasp_ros.planner.gripper_candidates import gripper_grasp_candidates

        candidates = gripper_grasp_candidates(om, candidates, options.gripper_constraints, gap)
        if not candidates:
            return (
                "no final grasp in first-order form closure that the robot's "
                "grippers can hold (stroke, reach, the two hands' footprints)"
            )
    if not candidates:
        return (
            "no final grasp in first-order form closure exists on this object's "
            "facets for the finger radius (contacts do not fit)"
        )
    return candidates


def _run_lanes(jobs: Lanes, options: PlanOptions, t_start: float, radius: float) -> PlanResult:
    """Run the attempts until one certifies or time is up.

    The answer is the lane's first job in order that certifies, as with one worker: a
    certified attempt waits for the attempts of its lane that were started before it, so
    the same request gives the same plan however the solves interleave."""
    attempts: list[Attempt] = []
    last_solver: dict = {}
    best = None  # (ticket, attempt, result, limits, level)
    deadline = t_start + options.time_limit + OVERRUN_GRACE
    for ticket, outcome, running in completed_attempts(
        jobs, options.workers, run_attempt, deadline
    ):
        if outcome is None:  # still running at the deadline: stopped
            facets, loop = jobs.describe(ticket)
            attempts.append(
                Attempt(
                    facets,
                    "Time limit reached",
                    "stopped at the planning time limit",
                    0.0,
                    False,
                    loop,
                )
            )
            continue
        attempt, result, limits, level = outcome
        attempts.append(attempt)
        jobs.escalate(attempt, level)
        if result is not None:
            last_solver = result[2]
            if (attempt.certified or not options.verify) and (
                best is None or (ticket[0] == best[0][0] and ticket < best[0])
            ):
                best = (ticket, attempt, result, limits, level)
                jobs.done = True  # start nothing new
        if best is not None and not any(r[0] == best[0][0] and r < best[0] for r in running):
            return _answer(best, attempts, t_start, radius)
    if best is not None:  # earlier attempts of its lane were stopped at the deadline
        return _answer(best, attempts, t_start, radius)
    reason = _summary(attempts, options, time.perf_counter() - t_start)
    res = _failed(reason, attempts, t_start, options, radius)
    res.solver = last_solver
    return res


def _answer(best, attempts: list[Attempt], t_start: float, radius: float) -> PlanResult:
    _, attempt, (waypoints, certificate, solver_stats), limits, _ = best
    now = time.perf_counter() - t_start
    return PlanResult(
        attempt.certified,
        waypoints,
        limits,
        certificate,
        solver_stats,
        attempts,
        "" if attempt.certified else attempt.reason,
        now if attempt.certified else None,
        now,
        radius,
    )


def _summary(attempts: list[Attempt], options: PlanOptions, elapsed: float) -> str:
    if not attempts:
        return f"time limit of {options.time_limit:g} s reached before any MIP was solved"
    rejected = [a for a in attempts if a.reason.startswith("verifier")]
    infeasible = [a for a in attempts if a.status.lower().startswith("infeasible")]
    grasps = len({a.candidate for a in attempts})
    parts = [
        f"{len(attempts)} MIPs over {grasps} final grasp{'s' if grasps > 1 else ''} "
        f"tried in {elapsed:.1f} s"
    ]
    if len(infeasible) == len(attempts):
        # Every model level is a sound MIQP1: a smaller range or a box is a smaller demand.
        what = "Q0 box or " if options.q0_box is not None else ""
        parts.append(
            f"all infeasible: a smaller {what}rotation range than "
            f"±{math.degrees(options.theta):g}° may be feasible"
        )
    elif infeasible:
        parts.append(f"{len(infeasible)} MIPs infeasible")
    if rejected:
        parts.append(f"{len(rejected)} rejected by the verifier (last: {rejected[-1].reason})")
    others = [a for a in attempts if a not in rejected and a not in infeasible]
    if others:
        parts.append(f"{len(others)} without a solution ({others[-1].status})")
    return "; ".join(parts)


def _failed(reason, attempts, t_start, options, radius) -> PlanResult:
    return PlanResult(
        False,
        None,
        [],
        None,
        {},
        attempts,
        reason,
        None,
        time.perf_counter() - t_start,
        radius if radius is not None else 0.0,
    )
