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
    # footprints 2 x 1 cm (long side along the closing axis), 0.5 cm apart at least
    right = Gripper((0, 1), (0.0, np.pi / 2), (0.02, 0.06), box_a, box_b, "right", (0.02, 0.01))
    left = Gripper((2, 3), (0.0, np.pi / 2), (0.02, 0.06), box_a, box_b, "left", (0.02, 0.01))
    return GripperConstraints((right, left), hand_clearance=0.005)


def _values(model, fingers, yaws=(0, 1), direction=0):
    """Finger positions (one array for every waypoint, or one per waypoint), the yaw index
    per hand and the separating direction index of every segment."""
    fingers = np.asarray(fingers, float)
    per_t = fingers if fingers.ndim == 3 else [fingers] * len(model.p)
    values = {f"p[{t}]": f.T for t, f in enumerate(per_t)}
    values["robot.yaw[0]"] = np.eye(2)[yaws[0]]  # 0: closes along x, 1: along y
    values["robot.yaw[1]"] = np.eye(2)[yaws[1]]
    for k in range(len(model.p) - 1):
        values[f"robot.hand_separation[{k}]"] = np.eye(8)[direction]  # 0: left is +x of right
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


def test_hands_side_by_side_need_only_their_footprints_apart():
    """Two hands closing along y, centres 1.6 cm apart in x: footprints 1 cm wide with 0.5 cm
    between them fit (a disc around each 2 x 1 cm footprint would ask 2.7 cm); 1.2 cm does
    not."""
    model = _model()
    add_gripper_constraints(model, _constraints())
    side = np.array([[0.0, -2.0], [0.0, 2.0], [1.6, -2.0], [1.6, 2.0]])
    assert model.program.violations(_values(model, side, yaws=(1, 1))) == {}
    close = side + np.array([[0, 0], [0, 0], [-0.4, 0], [-0.4, 0]])
    for direction in range(8):
        assert "robot.hand_distance" in model.program.violations(
            _values(model, close, yaws=(1, 1), direction=direction))
    # closing along x and stacked in y, the hands need only their widths apart: 3 cm is
    # enough, 1.4 cm is not
    along_x = np.array([[-2.0, 0.0], [2.0, 0.0], [-0.4, 3.0], [3.6, 3.0]])
    assert model.program.violations(_values(model, along_x, (0, 0), direction=2)) == {}
    assert "robot.hand_distance" in model.program.violations(
        _values(model, along_x - [[0, 0], [0, 0], [0, 1.6], [0, 1.6]], (0, 0), direction=2))


def test_one_separating_axis_holds_along_each_segment():
    """Hands that swap sides between two waypoints pass through each other on the way:
    apart at both waypoints, but no single axis separates both, so no direction works."""
    model = _model(steps=2)
    add_gripper_constraints(model, _constraints())
    right = [[-1.0, -2.0], [-1.0, 2.0]]
    swap = np.array([right + [[4.0, -2.0], [4.0, 2.0]], right + [[-6.0, -2.0], [-6.0, 2.0]]])
    for direction in range(8):
        assert "robot.hand_distance" in model.program.violations(
            _values(model, swap, yaws=(1, 1), direction=direction))
    stay = np.array([right + [[4.0, -2.0], [4.0, 2.0]], right + [[4.0, 1.0], [4.0, 5.0]]])
    assert model.program.violations(_values(model, stay, yaws=(1, 1))) == {}
