"""Plan a certified grasp from Python: what `certgrasp plan`, `certgrasp bench`,
`certgrasp batch` and the planner node all call, so the same request gets the same plan.

    from certgrasp_ros import api
    from certgrasp_ros.planner import PlanOptions

    outcome = api.plan("square", PlanOptions(time_limit=20.0), theta_deg=10.0)
    print(outcome.certified, outcome.reason)

A request is an object (a name from config/objects.yaml, an object file, or a loaded
object), the planner's options, a rotation range, and optionally a robot: its gripper
constraints go into the MIP, and its joint trajectory is added and checked, since a
certified plan the arms cannot execute is of no use on that robot. Nothing is certified
unless the independent verifier says so. Without a range, the widest of WIDEST_FIRST that
certifies is planned: the paper's ±22.5° is more than some object and gripper pairs allow
(the T with YuMi's 50 mm stroke certifies at ±12.5°, not at ±22.5° or ±17.5°), and a user
who names no range wants a plan, told which range it certifies and why the wider ones
failed.

Plain Python; the heavy imports (CasADi, Pinocchio) stay inside the functions, so the
CLI's help and its bad-input errors do not wait for them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from certgrasp_ros.errors import InputError, NotCertifiedError

# Tried in turn when no range is named (deg): the paper's robot range first, then 5° less
# each time. Each gets the request's whole time limit.
WIDEST_FIRST = (22.5, 17.5, 12.5, 7.5)


@dataclass
class PlanOutcome:
    """One request's answer: certified means usable (a robot plan also needs its joint
    trajectory); `plan` is the plan file's content, `result` the planner's own record
    (`certgrasp_ros.planner.PlanResult`: attempts, solver statistics, certificate)."""

    certified: bool
    reason: str  # why not certified ("" when certified)
    theta_deg: float  # the rotation range this answer is for
    posed_a_mip: bool  # False: refused before any MIP (a narrower range asks the same)
    result: object
    plan: dict
    wider_failures: list[dict] = field(default_factory=list)  # [{"theta_deg", "reason"}]


def plan(
    obj,
    options=None,
    *,
    theta_deg: float | None = None,
    robot: str | None = None,
    goal: tuple[float, float, float] | None = None,
) -> PlanOutcome:
    """Plan and verify `obj` with `options` (a `PlanOptions`; its theta is set per range).

    `theta_deg` asks for that range only; None tries `ranges_to_try` in turn and keeps the
    first certified answer, else the narrowest one tried, naming the wider failures. With
    `robot`, the robot's gripper constraints (unless `options` has some) in the frame of
    `goal` (x, y in m, yaw in rad, in the grasp frame; it is also recorded in the plan).
    Raises InputError for bad input (unknown object or robot, a range the box cannot fit).
    """
    from certgrasp_ros.geometry.objects import load_object
    from certgrasp_ros.planner import PlanOptions

    obj = load_object(obj)
    options = PlanOptions() if options is None else options
    if robot and options.gripper_constraints is None:
        options = replace(options, gripper_constraints=robot_gripper_constraints(robot, goal))
    ranges = ranges_to_try(theta_deg, options.q0_box)
    failures: list[dict] = []
    for theta in ranges:
        outcome = plan_range(obj, options, theta, robot, goal)
        if outcome.certified or not outcome.posed_a_mip or theta == ranges[-1]:
            outcome.wider_failures = failures
            return outcome
        failures.append({"theta_deg": theta, "reason": outcome.reason})
    raise ValueError("no range to try")


def ranges_to_try(theta_deg: float | None, q0_box: tuple[float, ...] | None = None) -> list[float]:
    """[theta_deg] when a range is named; else WIDEST_FIRST without the ranges narrower than
    the box's θ extent, which could not hold the box (InputError if none is left)."""
    if theta_deg is not None:
        return [theta_deg]
    ranges = [t for t in WIDEST_FIRST if q0_box is None or (-t <= q0_box[4] and q0_box[5] <= t)]
    if not ranges:
        raise InputError(
            f"the Q0 box's θ range [{q0_box[4]:g}, {q0_box[5]:g}]° is wider than "
            f"±{WIDEST_FIRST[0]:g}°, the widest range tried; name a range"
        )
    return ranges


def robot_gripper_constraints(name: str, goal: tuple[float, float, float] | None = None):
    """The robot's planar gripper constraints (robot package) in the frame of `goal` (default
    the grasp frame's origin), or InputError."""
    try:
        from certgrasp_ros.robot.planning_constraints import gripper_constraints
    except ImportError as exc:  # the robot package is optional for free-finger plans
        raise InputError(f"--robot {name}: robot support is not installed ({exc})") from None
    return gripper_constraints(name) if goal is None else gripper_constraints(name, goal=goal)


def load_and_verify(path, *, q0_box: tuple[float, ...] | None = None, executable: bool = False):
    """(plan, certificate): the plan file with its certificate recomputed by the verifier
    from the file alone, its joint trajectory included (forward kinematics at every stream
    sample, named in the certificate by its digest). `executable` refuses a plan without a
    joint trajectory (InputError) before verifying it."""
    from certgrasp_ros.plan_file import load_plan
    from certgrasp_ros.verifier import verify_plan_dict

    plan = load_plan(path)
    if executable and "joint_trajectory" not in plan:
        raise InputError(f"plan file {path} has no joint_trajectory (plan it with --robot yumi)")
    cert = verify_plan_dict(plan, q0_box=q0_box)
    plan["certificate"] = cert.to_dict()
    return plan, cert


def plan_range(
    obj,
    options,
    theta_deg: float,
    robot: str | None = None,
    goal: tuple[float, float, float] | None = None,
) -> PlanOutcome:
    """One range: plan and verify and, for a robot, add the joint trajectory (a certified
    plan without one is not usable). When the arms of a certified plan collide, the range
    is planned once more with the hands separated only along the middle one of the robot's
    separating directions (YuMi: side by side), with its own time limit."""
    options = replace(options, theta=math.radians(theta_deg))
    outcome, collided = _plan_range_once(obj, options, theta_deg, robot, goal)
    gc = options.gripper_constraints
    if collided and gc is not None and len(gc.directions) > 1:
        middle = len(gc.directions) // 2
        strict = replace(
            options, gripper_constraints=replace(gc, directions=gc.directions[middle : middle + 1])
        )
        retry, _ = _plan_range_once(obj, strict, theta_deg, robot, goal)
        if retry.certified:
            return retry
    return outcome


def _plan_range_once(obj, options, theta_deg, robot, goal) -> tuple[PlanOutcome, bool]:
    from certgrasp_ros.planner import plan_grasp

    collided = False
    result = plan_grasp(obj, options)
    certified, reason = result.certified, result.reason
    plan = result.plan_dict(obj)
    if goal is not None:
        plan["goal"] = list(goal)
    if certified and robot:
        failure = add_joint_trajectory(plan, robot)
        if failure:
            certified, collided = False, isinstance(failure, Collision)
            reason = f"certified plan, but no executable joint trajectory: {failure}"
        elif failure := certify_joint_trajectory(plan):
            certified = False
            reason = f"certified plan, but its joint trajectory is not: {failure}"
    outcome = PlanOutcome(certified, reason, theta_deg, bool(result.attempts), result, plan)
    return outcome, collided


class Collision(str):
    """The reason a joint trajectory failed when its links touch: the plan may succeed with
    the hands kept further apart."""


def add_joint_trajectory(plan: dict, name: str) -> str | None:
    """Add the joint trajectory to a certified plan; returns a reason when it fails (a
    `Collision` reason when only the arms' links touch)."""
    from certgrasp_ros.robot.errors import CollisionError
    from certgrasp_ros.robot.joint_trajectory import plan_joint_trajectory

    try:
        extra = plan_joint_trajectory(plan, name)
    except CollisionError as exc:
        return Collision(str(exc))
    except (InputError, NotCertifiedError, RuntimeError, ValueError) as exc:
        return str(exc)
    plan.update(extra)
    plan["robot"] = name
    return None


def certify_joint_trajectory(plan: dict) -> str | None:
    """The verifier's trajectory check (verifier/trajectory.py) folded into the plan's
    certificate, which then names the trajectory by its digest; the reason when it fails."""
    from certgrasp_ros.verifier.trajectory import (
        add_trajectory_check,
        check_plan_trajectory,
        mismatch_reason,
    )

    try:
        check = check_plan_trajectory(plan)
    except InputError as exc:
        return str(exc)
    plan["certificate"] = add_trajectory_check(plan.get("certificate") or {}, check)
    return None if check is None or check.matches else mismatch_reason(check)
