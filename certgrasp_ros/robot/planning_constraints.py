"""What the MIP needs to know about the robot, as plain planar data.

Per gripper: which two planner fingers it holds (i, j), the yaw candidates (direction from
finger i to finger j, rad), the opening range |p_j - p_i| (m, inside the stroke by
`opening_margin`) and the arm's reach region A @ c <= b for the gripper centre
c = (p_i + p_j) / 2 (goal frame, m), valid with vertical fingers for every yaw candidate on the
plane and at the approach height, and its footprint. Plus the clearance between the two
grippers' footprints.
Nothing heavy runs here: reach regions come from the shipped/cached file (see reach.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.robot.config import RobotConfig, load_robot_config
from certgrasp_ros.robot.footprint import footprint_polygon
from certgrasp_ros.robot.model import RobotModel
from certgrasp_ros.robot.reach import reach_regions

# m the planner keeps beyond the trajectory check's hand clearance, so that a plan at the
# planner's bound never fails the check by rounding
CLEARANCE_MARGIN = 0.001


def gripper_constraint_data(
    cfg: RobotConfig | str, *, goal: Sequence[float] = (0.0, 0.0, 0.0), compute: bool = True
) -> dict:
    """The constraint data as plain Python/numpy (no planner import), in the goal frame.

    `goal` = (x, y, yaw) of the object's goal pose in the grasp frame (the plan's "goal"); the
    planner's waypoints live in that goal frame, so reach regions and yaws are moved into it:
    c_grasp = R(yaw) c_goal + (x, y) gives A R c_goal <= b - A (x, y), psi_goal = psi - yaw.
    """
    cfg = load_robot_config(cfg)
    robot = RobotModel(cfg)
    regions = reach_regions(cfg, compute=compute)
    try:
        gx, gy, gyaw = (float(v) for v in goal)
    except (TypeError, ValueError):
        raise InputError("goal must be three numbers (x, y, yaw)") from None
    if not all(math.isfinite(v) for v in (gx, gy, gyaw)):
        raise InputError("goal must be finite")
    rot = np.array([[math.cos(gyaw), -math.sin(gyaw)], [math.sin(gyaw), math.cos(gyaw)]])
    grippers = []
    polygon = tuple(map(tuple, footprint_polygon(robot)))
    for arm in robot.arms.values():
        lo, hi = arm.opening_range()
        region = regions[arm.name]
        yaws = tuple(math.remainder(psi - gyaw, 2.0 * math.pi) for psi in cfg.yaw_candidates)
        grippers.append(
            {
                "name": arm.name,
                "fingers": tuple(arm.config.planner_fingers),
                "yaw_candidates": yaws,
                "opening": (lo + cfg.opening_margin, hi - cfg.opening_margin),
                "reach_A": region.A @ rot,
                "reach_b": region.b - region.A @ np.array([gx, gy]),
                "footprint": polygon,
                "yaw_half_width": cfg.yaw_half_width,
            }
        )
    # None: the planner's own set of separating directions (all round, so any goal yaw)
    directions = (
        None
        if cfg.hand_separation is None
        else tuple(math.remainder(a - gyaw, 2 * math.pi) for a in cfg.hand_separation)
    )
    return {
        "grippers": grippers,
        "hand_clearance": cfg.hand_clearance + CLEARANCE_MARGIN,
        "directions": directions,
    }


def gripper_constraints(
    cfg: RobotConfig | str, *, goal: Sequence[float] = (0.0, 0.0, 0.0), compute: bool = True
):
    """`certgrasp_ros.planner.gripper_constraints.GripperConstraints` for this robot, in the
    goal frame of a plan whose object goal pose in the grasp frame is `goal` (x, y, yaw)."""
    # Imported here: the dataclasses belong to the planner package.
    from certgrasp_ros.planner.gripper_constraints import Gripper, GripperConstraints

    data = gripper_constraint_data(cfg, goal=goal, compute=compute)
    grippers = tuple(
        Gripper(
            fingers=g["fingers"],
            yaw_candidates=g["yaw_candidates"],
            opening=g["opening"],
            reach_A=g["reach_A"],
            reach_b=g["reach_b"],
            name=g["name"],
            footprint=g["footprint"],
            yaw_half_width=g["yaw_half_width"],
        )
        for g in data["grippers"]
    )
    chosen = {} if data["directions"] is None else {"directions": data["directions"]}
    return GripperConstraints(grippers=grippers, hand_clearance=data["hand_clearance"], **chosen)
