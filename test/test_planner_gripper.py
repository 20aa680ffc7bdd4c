"""Robot constraint groups inside MIQP1, checked with hand-made finger positions."""

from __future__ import annotations

import numpy as np

from certgrasp_ros.planner import model as M
from certgrasp_ros.planner.gripper_constraints import (
    Gripper,
    GripperConstraints,
    add_gripper_constraints,
)
from certgrasp_ros.planner.object_model import ObjectModel
from certgrasp_ros.planner.program import LinearProgram
from certgrasp_ros.planner.schedule import make_schedule


def _model(steps: int = 3):
    prog = LinearProgram()
    p = [prog.variable(f"p[{t}]", (2, 4)) for t in range(steps)]
    om = ObjectModel("box", 0.004, [], [], [], (-10.0, -10.0, 10.0, 10.0), np.zeros((0, 0)))
    return M.Miqp1(prog, p, make_schedule(0.2, steps), om, None)


def _constraints():
    box_a, box_b = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]]), np.full(4, 0.08)
    right = Gripper((0, 1), (0.0, np.pi / 2), (0.02, 0.06), box_a, box_b, "right")
    left = Gripper((2, 3), (0.0, np.pi / 2), (0.02, 0.06), box_a, box_b, "left")
    return GripperConstraints((right, left), min_hand_distance=0.03)


def _values(model, fingers):
    values = {f"p[{t}]": fingers.T for t in range(len(model.p))}
    values["robot.yaw[0]"] = [1.0, 0.0]  # right hand closes along x
    values["robot.yaw[1]"] = [0.0, 1.0]  # left hand closes along y
    for t in range(len(model.p)):
        values[f"robot.hand_separation[{t}]"] = np.eye(8)[0]  # left centre is +x of right
    return values


def test_fingers_on_the_closing_axes_within_reach_satisfy_every_group():
    model = _model()
    add_gripper_constraints(model, _constraints())
    fingers = np.array([[-4.0, 0.0], [0.0, 0.0], [3.0, -2.0], [3.0, 2.0]])  # cm
    assert model.program.violations(_values(model, fingers)) == {}


def test_off_axis_too_wide_or_too_close_hands_are_rejected():
    model = _model()
    add_gripper_constraints(model, _constraints())
    off_axis = np.array([[-4.0, 0.0], [0.0, 1.0], [3.0, -2.0], [3.0, 2.0]])
    assert "robot.closing_axis" in model.program.violations(_values(model, off_axis))
    too_wide = np.array([[-7.0, 0.0], [0.0, 0.0], [3.0, -2.0], [3.0, 2.0]])
    assert "robot.opening" in model.program.violations(_values(model, too_wide))
    close_hands = np.array([[-4.0, 0.0], [0.0, 0.0], [-1.0, -2.0], [-1.0, 2.0]])
    assert "robot.hand_distance" in model.program.violations(_values(model, close_hands))
    out_of_reach = np.array([[4.0, 9.0], [8.0, 9.0], [3.0, -2.0], [3.0, 2.0]])
    assert "robot.reach" in model.program.violations(_values(model, out_of_reach))
