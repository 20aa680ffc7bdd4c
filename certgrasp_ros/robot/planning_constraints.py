"""What the MIP needs to know about the robot, as plain planar data.

Per gripper: which two planner fingers it holds (i, j), the yaw candidates (direction from
finger i to finger j in the grasp frame, rad), the opening range |p_j - p_i| (m, inside the
stroke by `opening_margin`) and the arm's reach region A @ c <= b for the gripper centre
c = (p_i + p_j) / 2 (grasp frame, m), valid with vertical fingers for every yaw candidate on the
plane and at the approach height. Plus the minimum distance between the two gripper centres.
Nothing heavy runs here: reach regions come from the shipped/cached file (see reach.py).
"""

from __future__ import annotations

from certgrasp_ros.robot.config import RobotConfig, load_robot_config
from certgrasp_ros.robot.model import RobotModel
from certgrasp_ros.robot.reach import reach_regions


def gripper_constraint_data(cfg: RobotConfig | str, *, compute: bool = True) -> dict:
    """The constraint data as plain Python/numpy (no planner import)."""
    cfg = load_robot_config(cfg)
    robot = RobotModel(cfg)
    regions = reach_regions(cfg, compute=compute)
    grippers = []
    for arm in robot.arms.values():
        lo, hi = arm.opening_range()
        region = regions[arm.name]
        grippers.append({
            "name": arm.name,
            "fingers": tuple(arm.config.planner_fingers),
            "yaw_candidates": tuple(cfg.yaw_candidates),
            "opening": (lo + cfg.opening_margin, hi - cfg.opening_margin),
            "reach_A": region.A.copy(),
            "reach_b": region.b.copy(),
        })
    return {"grippers": grippers, "min_hand_distance": cfg.min_hand_distance}


def gripper_constraints(cfg: RobotConfig | str, *, compute: bool = True):
    """`certgrasp_ros.planner.gripper_constraints.GripperConstraints` for this robot."""
    # Imported here: the dataclasses belong to the planner package.
    from certgrasp_ros.planner.gripper_constraints import Gripper, GripperConstraints

    data = gripper_constraint_data(cfg, compute=compute)
    grippers = tuple(Gripper(fingers=g["fingers"], yaw_candidates=g["yaw_candidates"],
                             opening=g["opening"], reach_A=g["reach_A"], reach_b=g["reach_b"],
                             name=g["name"]) for g in data["grippers"])
    return GripperConstraints(grippers=grippers, min_hand_distance=data["min_hand_distance"])
