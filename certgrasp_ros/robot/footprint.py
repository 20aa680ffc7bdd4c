"""A gripper's footprint on the grasp plane: what two hands side by side must keep apart.

The planner keeps the two footprints apart (planner/gripper_constraints.py) and the
trajectory check measures their distance; both read the polygon from here. With
`gripper_footprint: collision` it is the gripper's own collision hull seen from above (the
body at the height of the other hand's body), together with both finger cylinders at full
opening, in the tool frame (x along the closing axis, origin between the fingers).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from certgrasp_ros.errors import InputError
from certgrasp_ros.robot.model import RobotModel

GRIPPER_HULL = "gripper_base"  # the collision-hull name of the gripper body


def footprint_polygon(robot: RobotModel) -> np.ndarray:
    """(k, 2) convex polygon (m, tool frame, counter-clockwise) of one gripper."""
    cfg = robot.cfg
    if cfg.gripper_footprint != "collision":
        return np.asarray(cfg.gripper_footprint, float)
    if cfg.collision is None:
        raise InputError(f"{cfg.name}: gripper_footprint 'collision' needs a collision model")
    from certgrasp_ros.robot.collision import load_hulls

    hulls = load_hulls(cfg.collision.hulls)
    if GRIPPER_HULL not in hulls:
        raise InputError(f"{cfg.name}: no {GRIPPER_HULL!r} hull for the gripper footprint")
    arm = next(iter(robot.arms.values()))
    # hull vertices in the tool frame: gripper frame -> tool frame (a fixed placement)
    model = robot.model
    gripper = model.frames[model.getFrameId(arm.config.gripper_frame)].placement
    tool = model.frames[arm.tool_frame].placement
    toolMgripper = tool.inverse() * gripper
    pts = [toolMgripper.act(p)[:2] for p in hulls[GRIPPER_HULL]]
    half = 0.5 * arm.opening_range()[1] + cfg.finger_radius
    r = cfg.finger_radius
    pts += [np.array([sx * half, sy * r]) for sx in (-1, 1) for sy in (-1, 1)]
    pts = np.asarray(pts)
    return pts[ConvexHull(pts).vertices]


def placed_footprint(finger_a, finger_b, polygon) -> np.ndarray:
    """`polygon` (tool frame) placed around the midpoint of two fingers (plane coordinates),
    its x axis along a -> b: where a gripper holding them covers the plane."""
    a, b = np.asarray(finger_a, float)[:2], np.asarray(finger_b, float)[:2]
    d = b - a
    norm = float(np.linalg.norm(d))
    u = d / norm if norm > 0 else np.array([1.0, 0.0])
    n = np.array([-u[1], u[0]])
    return 0.5 * (a + b) + np.asarray(polygon, float) @ np.array([u, n])


def plan_footprints(plan: dict) -> list[list[np.ndarray]]:
    """Per waypoint, each gripper's footprint (k, 2) in the plan's goal frame, at the yaw its
    two fingers give: what `certgrasp show` draws of a robot plan."""
    from certgrasp_ros.robot.config import load_robot_config

    robot = RobotModel(load_robot_config(str(plan["robot"])))
    polygon = footprint_polygon(robot)
    out = []
    for fingers in np.asarray(plan["waypoints"], float):
        out.append(
            [
                placed_footprint(
                    fingers[arm.config.planner_fingers[0]],
                    fingers[arm.config.planner_fingers[1]],
                    polygon,
                )
                for arm in robot.arms.values()
            ]
        )
    return out
