"""One planning request as `certgrasp plan`, `certgrasp bench` and the planner node run it:
plan and verify and, for a robot, its gripper constraints and the joint trajectory. Plain
Python, so the node does not import a CLI module; imports stay lazy, as the CLI's help and
bad-input errors must not wait for CasADi or Pinocchio.
"""

from __future__ import annotations

import math
from dataclasses import replace

from certgrasp_ros.errors import InputError, NotCertifiedError
from certgrasp_ros.plan_ranges import RangeOutcome, plan_widest


def robot_gripper_constraints(name: str):
    """The robot's planar gripper constraints (robot package), or InputError."""
    try:
        from certgrasp_ros.robot.planning_constraints import gripper_constraints
    except ImportError as exc:  # the robot package is optional for free-finger plans
        raise InputError(f"--robot {name}: robot support is not installed ({exc})") from None
    return gripper_constraints(name)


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


class Collision(str):
    """The reason a joint trajectory failed when its links touch: the plan may succeed with
    the hands kept further apart."""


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


def plan_range(obj, options, robot: str | None = None,
               goal: tuple[float, float, float] | None = None) -> RangeOutcome:
    """One range: plan and verify and, for a robot, add the joint trajectory (a certified
    plan without one is not usable); payload (planner result, plan dict). When the arms of
    a certified plan collide, the range is planned once more with the hands separated only
    along the middle one of the robot's separating directions (YuMi: side by side), with
    its own time limit."""
    outcome, collided = _plan_range_once(obj, options, robot, goal)
    gc = options.gripper_constraints
    if collided and gc is not None and len(gc.directions) > 1:
        middle = len(gc.directions) // 2
        strict = replace(options, gripper_constraints=replace(
            gc, directions=gc.directions[middle:middle + 1]))
        retry, _ = _plan_range_once(obj, strict, robot, goal)
        if retry.certified:
            return retry
    return outcome


def _plan_range_once(obj, options, robot, goal) -> tuple[RangeOutcome, bool]:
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
    return RangeOutcome(certified, reason, bool(result.attempts), (result, plan)), collided


def plan_request(obj, options, ranges: list[float], robot: str | None = None,
                 goal: tuple[float, float, float] | None = None) -> RangeOutcome:
    """`plan_range` over `ranges` (deg) by `plan_widest`: `options` with each range's theta."""
    return plan_widest(
        lambda theta: plan_range(obj, replace(options, theta=math.radians(theta)), robot, goal),
        ranges)
