"""IK round trips and joint-limit handling on the YuMi model."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from certgrasp_ros.robot.ik import arm_seeds, solve_arm_ik, solve_arm_ik_seeds, tool_yaw
from certgrasp_ros.robot.model import RobotModel


@pytest.fixture(scope="module")
def robot():
    return RobotModel("yumi")


@pytest.mark.parametrize("arm_name", ["right", "left"])
def test_round_trip_random_configurations(robot, arm_name):
    """FK of a random q -> IK from a perturbed seed -> the same tool placement."""
    arm = robot.arms[arm_name]
    rng = np.random.default_rng(7)
    margin = 0.3
    for _ in range(10):
        q = robot.q_neutral.copy()
        q[arm.q_idx] = rng.uniform(arm.lower + margin, arm.upper - margin)
        robot.forward(q)
        oMtarget = robot.data.oMf[arm.tool_frame].copy()
        seed = q.copy()
        seed[arm.q_idx] += rng.normal(0.0, 0.15, size=7)
        res = solve_arm_ik(robot, arm, oMtarget, seed)
        assert res.converged, res.message
        robot.forward(res.q)
        reached = robot.data.oMf[arm.tool_frame]
        assert np.linalg.norm(reached.translation - oMtarget.translation) < 2e-5
        assert np.linalg.norm(pin.log3(reached.rotation.T @ oMtarget.rotation)) < 2e-4
        assert np.all(res.q[arm.q_idx] >= arm.lower) and np.all(res.q[arm.q_idx] <= arm.upper)


@pytest.mark.parametrize("arm_name,y", [("right", -0.1), ("left", 0.1)])
def test_vertical_fingers_every_yaw_from_fresh_seeds(robot, arm_name, y):
    """Targets on the grasp plane with fingers down: fresh multi-seed solves converge, the
    fingers stand vertical and the closing axis has the requested yaw."""
    arm = robot.arms[arm_name]
    for yaw in robot.cfg.yaw_candidates:
        target = robot.tool_target([0.02, y], yaw, 0.0)
        res = solve_arm_ik_seeds(
            robot, arm, target, arm_seeds(robot, arm, robot.seed_configuration(), yaw)
        )
        assert res.converged, res.message
        robot.forward(res.q)
        assert robot.tool_axis_tilt(arm) < 1e-3
        assert abs(np.angle(np.exp(1j * (tool_yaw(robot, arm, res.q) - yaw)))) < 1e-3
        centre = robot.to_grasp(robot.data.oMf[arm.tool_frame].translation)
        np.testing.assert_allclose(centre, [0.02, y, 0.0], atol=2e-5)


def test_out_of_reach_target_is_reported_not_hidden(robot):
    arm = robot.arms["right"]
    target = robot.tool_target([1.5, -0.2], 0.0, 0.0)  # 1.9 m in front of the robot
    res = solve_arm_ik(robot, arm, target, robot.seed_configuration())
    assert not res.converged
    assert "did not converge" in res.message or "stalled" in res.message
    assert res.position_error > 0.5
    # joints stay inside limits minus the margin, whatever the solver tried
    m = robot.cfg.ik.joint_margin
    assert np.all(res.q[arm.q_idx] >= arm.lower + m - 1e-12)
    assert np.all(res.q[arm.q_idx] <= arm.upper - m + 1e-12)


def test_seed_outside_limits_is_clamped(robot):
    arm = robot.arms["left"]
    seed = robot.seed_configuration()
    seed[arm.q_idx[0]] = arm.upper[0] + 1.0  # yumi_joint_1_l far past its limit
    target = robot.tool_target([0.0, 0.12], 0.0, 0.0)
    res = solve_arm_ik(robot, arm, target, seed)
    assert res.q[arm.q_idx[0]] <= arm.upper[0]
    settings = dataclasses.replace(robot.cfg.ik, max_iterations=0)
    frozen = solve_arm_ik(robot, arm, target, seed, settings=settings)
    assert not frozen.converged
    assert frozen.q[arm.q_idx[0]] == pytest.approx(arm.upper[0] - robot.cfg.ik.joint_margin)


def test_limit_blocking_target_names_the_joint(robot):
    """A yaw the wrist could reach only past (artificially narrowed) limits of its two roll
    joints: IK fails and the message names the joints stuck at their limits."""
    arm = robot.arms["right"]
    q = robot.seed_configuration()
    m = robot.cfg.ik.joint_margin
    lower, upper = arm.lower.copy(), arm.upper.copy()
    for k in (4, 6):  # positions of yumi_joint_4_r and yumi_joint_6_r in the arm's joints
        lower[k], upper[k] = q[arm.q_idx[k]] - 0.1 - m, q[arm.q_idx[k]] + 0.1 + m
    narrowed = dataclasses.replace(arm, lower=lower, upper=upper)
    target = robot.tool_target([0.0, -0.12], tool_yaw(robot, arm, q) + 1.5, 0.0)
    res = solve_arm_ik(robot, narrowed, target, q)
    assert not res.converged
    assert "at joint limits" in res.message and "yumi_joint_6_r" in res.message
    assert np.all(res.q[arm.q_idx] >= lower + m - 1e-12)
    assert np.all(res.q[arm.q_idx] <= upper - m + 1e-12)
