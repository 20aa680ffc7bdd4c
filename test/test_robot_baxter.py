"""A second dual-arm robot (Baxter from example-robot-data) through the same code path."""

from __future__ import annotations

import numpy as np
import pytest

from certgrasp_ros.robot.config import load_robot_config
from certgrasp_ros.robot.demo_plans import squeeze_plan
from certgrasp_ros.robot.errors import KinematicsError
from certgrasp_ros.robot.ik import solve_arm_ik
from certgrasp_ros.robot.joint_trajectory import check_joint_trajectory, plan_joint_trajectory
from certgrasp_ros.robot.model import RobotModel
from certgrasp_ros.robot.planning_constraints import gripper_constraint_data


@pytest.fixture(scope="module")
def cfg():
    return load_robot_config("baxter")


def _plan(cfg, **kw):
    # gripper centres 2 x 0.075 m apart along x, closing axes along y (Baxter's yaw set)
    args = {"gap": (0.09, 0.075), "half_opening": (0.03, 0.022), "rotation": -np.pi / 2}
    args.update(kw)
    return squeeze_plan(finger_radius=cfg.finger_radius, **args)


def test_baxter_model_from_example_robot_data(cfg):
    assert "example-robot-data" in str(cfg.urdf)
    robot = RobotModel(cfg)
    assert robot.model.nq == 17  # 14 arm joints, 2 grippers (mimic jaws), head_pan (locked)
    for arm in robot.arms.values():
        lo, hi = arm.opening_range()
        assert lo == pytest.approx(0.0315) and hi == pytest.approx(0.073166)


def test_baxter_ik_round_trip(cfg):
    robot = RobotModel(cfg)
    rng = np.random.default_rng(5)
    for arm in robot.arms.values():
        q = robot.seed_configuration()
        q[arm.q_idx] += rng.normal(0.0, 0.2, 7)
        robot.forward(q)
        target = robot.data.oMf[arm.tool_frame].copy()
        res = solve_arm_ik(robot, arm, target, robot.seed_configuration())
        assert res.converged, res.message


def test_baxter_constraints_build(cfg):
    data = gripper_constraint_data(cfg, compute=False)
    assert [g["fingers"] for g in data["grippers"]] == [(0, 1), (2, 3)]
    assert data["grippers"][0]["opening"] == pytest.approx((0.0325, 0.072166))


def test_baxter_trajectory_passes_checks(cfg):
    out = plan_joint_trajectory(_plan(cfg), cfg)
    assert out["robot"] == "baxter"
    assert out["finger_links"] == [
        "r_gripper_r_finger_tip",
        "r_gripper_l_finger_tip",
        "l_gripper_r_finger_tip",
        "l_gripper_l_finger_tip",
    ]
    names = out["joint_trajectory"]["joint_names"]
    assert names[:7] == list(cfg.arm("right").joints) and names[-1] == "l_gripper_l_finger_joint"
    assert out["kinematics"]["max_finger_error_m"] < 1e-3
    check_joint_trajectory(out, cfg)


def test_baxter_out_of_reach_is_refused(cfg):
    with pytest.raises(KinematicsError, match="cannot reach"):
        plan_joint_trajectory(_plan(cfg, offset=(0.8, 0.0)), cfg)


def test_baxter_gripper_constraints_dataclasses(cfg):
    pytest.importorskip("certgrasp_ros.planner.gripper_constraints")
    from certgrasp_ros.robot.planning_constraints import gripper_constraints

    gc = gripper_constraints(cfg, compute=False)
    assert [g.name for g in gc.grippers] == ["right", "left"]
    from certgrasp_ros.planner.gripper_constraints import rectangle
    from certgrasp_ros.robot.planning_constraints import CLEARANCE_MARGIN

    assert gc.hand_clearance == pytest.approx(0.005 + CLEARANCE_MARGIN)
    assert all(g.footprint == rectangle(0.135, 0.135) for g in gc.grippers)
    assert all(g.yaw_half_width == 0.0 for g in gc.grippers)  # Baxter: fixed closing axes
