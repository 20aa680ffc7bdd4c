"""urdf/yumi.urdf against the published YuMi numbers, composed by hand with numpy.

The joint table below is copied from the community YuMi description's kinematic facts
(shared/data/yumi_kinematics.yaml); the expected transforms never touch Pinocchio or the URDF.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from certgrasp_ros.paths import urdf_path
from certgrasp_ros.robot.config import load_robot_config
from certgrasp_ros.robot.model import RobotModel

H = 1.57079632679
# joint, xyz, rpy (kinematic order 1, 2, 7, 3, 4, 5, 6)
RIGHT = [
    ("yumi_joint_1_r", [0.05355, -0.0725, 0.41492], [-0.9795, -0.5682, -2.3155]),
    ("yumi_joint_2_r", [0.03, 0.0, 0.1], [H, 0.0, 0.0]),
    ("yumi_joint_7_r", [-0.03, 0.17283, 0.0], [-H, 0.0, 0.0]),
    ("yumi_joint_3_r", [-0.04188, 0.0, 0.07873], [H, -H, 0.0]),
    ("yumi_joint_4_r", [0.0405, 0.16461, 0.0], [-H, 0.0, 0.0]),
    ("yumi_joint_5_r", [-0.027, 0.0, 0.10039], [H, 0.0, 0.0]),
    ("yumi_joint_6_r", [0.027, 0.029, 0.0], [-H, 0.0, 0.0]),
]
LEFT = [(name.replace("_r", "_l"), list(xyz), list(rpy)) for name, xyz, rpy in RIGHT]
LEFT[0] = ("yumi_joint_1_l", [0.05355, 0.07250, 0.41492], [0.9781, -0.5716, 2.3180])
MOUNT = ([0.0, 0.0, 0.007], [0.0, 0.0, 3.14159265359])
JAWS = {  # jaw link: (xyz, rpy) of its prismatic joint in gripper base; axis (-1, 0, 0)
    "finger_r": ([0.0, -0.0065, 0.0837], [0.0, 0.0, 0.0]),
    "finger_l": ([0.0, 0.0065, 0.0837], [0.0, 0.0, 3.14159265359]),
}


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def transform(xyz, rpy):
    """URDF origin: fixed-axis roll-pitch-yaw, R = Rz(y) Ry(p) Rx(r)."""
    T = np.eye(4)
    T[:3, :3] = rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])
    T[:3, 3] = xyz
    return T


def hand_fk(chain, q_arm, gripper, radius, length):
    """Gripper base and the two point-finger tips (jaw r, jaw l) in yumi_base_link."""
    T = np.eye(4)  # yumi_body == yumi_base_link
    for (_, xyz, rpy), qi in zip(chain, q_arm, strict=True):
        Rq = np.eye(4)
        Rq[:3, :3] = rot_z(qi)
        T = T @ transform(xyz, rpy) @ Rq
    T_base = T @ transform(*MOUNT)
    tips = []
    for jaw in ("finger_r", "finger_l"):
        slide = np.eye(4)
        slide[:3, 3] = np.array([-1.0, 0.0, 0.0]) * gripper  # prismatic axis (-1, 0, 0)
        T_jaw = T_base @ transform(*JAWS[jaw]) @ slide
        tips.append((T_jaw @ np.array([-radius, 0.0065, length, 1.0]))[:3])
    return T_base, tips


@pytest.fixture(scope="module")
def robot():
    return RobotModel("yumi")


def _pin_fk(robot, q_arms, grippers):
    q = robot.q_neutral.copy()
    for name, q_arm in q_arms.items():
        q[robot.arms[name].q_idx] = q_arm
        q[robot.arms[name].gripper_q_idx] = grippers[name]
    robot.forward(q)
    return lambda frame: robot.data.oMf[robot.model.getFrameId(frame)]


def test_urdf_loads_with_one_coordinate_per_gripper(robot):
    model = robot.model
    assert model.nq == 16 and model.nv == 16  # 14 arm joints + 2 grippers; _m joints mimic
    for x in ("r", "l"):
        mimic = model.joints[model.getJointId(f"gripper_{x}_joint_m")]
        assert mimic.shortname() == "JointModelMimic"
        for k in range(1, 8):
            assert model.existJointName(f"yumi_joint_{k}_{x}")
        for link in (
            f"gripper_{x}_base",
            f"gripper_{x}_finger_r",
            f"gripper_{x}_finger_l",
            f"gripper_{x}_finger_r_tip",
            f"gripper_{x}_finger_l_tip",
            f"yumi_link_7_{x}",
        ):
            assert model.existFrame(link), link
    assert model.existFrame("yumi_base_link") and model.existFrame("yumi_body")
    # kinematic order 1, 2, 7, 3, 4, 5, 6: each joint's parent is the previous one
    order = [1, 2, 7, 3, 4, 5, 6]
    for a, b in zip(order, order[1:], strict=False):
        child = model.getJointId(f"yumi_joint_{b}_r")
        assert model.names[model.parents[child]] == f"yumi_joint_{a}_r"


def test_urdf_limits_match_published_numbers():
    model = pin.buildModelFromUrdf(str(urdf_path("yumi.urdf")), True)
    published = {
        1: (2.94087978961, 3.14159265359),
        2: (None, 3.14159265359),
        4: (5.06145483078, 6.98131700798),
        6: (3.99680398707, 6.98131700798),
    }
    for k, (bound, vel) in published.items():
        j = model.joints[model.getJointId(f"yumi_joint_{k}_l")]
        if bound is not None:
            assert model.upperPositionLimit[j.idx_q] == pytest.approx(bound)
            assert model.lowerPositionLimit[j.idx_q] == pytest.approx(-bound)
        assert model.velocityLimit[j.idx_v] == pytest.approx(vel)
        assert model.effortLimit[j.idx_v] == pytest.approx(300.0)
    j2 = model.joints[model.getJointId("yumi_joint_2_r")]
    assert model.lowerPositionLimit[j2.idx_q] == pytest.approx(-2.50454747661)
    assert model.upperPositionLimit[j2.idx_q] == pytest.approx(0.759218224618)
    g = model.joints[model.getJointId("gripper_r_joint")]
    assert (model.lowerPositionLimit[g.idx_q], model.upperPositionLimit[g.idx_q]) == (0.0, 0.025)


@pytest.mark.parametrize("seed", [None, 0, 1, 2, 3, 4])
def test_fk_matches_hand_composition(robot, seed):
    cfg = load_robot_config("yumi")
    rng = np.random.default_rng(seed)
    q_arms, grippers = {}, {}
    for name in ("right", "left"):
        arm = robot.arms[name]
        q_arms[name] = np.zeros(7) if seed is None else rng.uniform(arm.lower, arm.upper)
        grippers[name] = 0.0 if seed is None else rng.uniform(0.0, 0.025)
    frame = _pin_fk(robot, q_arms, grippers)
    for name, chain, x in (("right", RIGHT, "r"), ("left", LEFT, "l")):
        T_base, (tip_r, tip_l) = hand_fk(
            chain, q_arms[name], grippers[name], cfg.finger_radius, cfg.finger_length
        )
        M = frame(f"gripper_{x}_base")
        np.testing.assert_allclose(M.homogeneous, T_base, atol=1e-9)
        np.testing.assert_allclose(frame(f"gripper_{x}_finger_r_tip").translation, tip_r, atol=1e-9)
        np.testing.assert_allclose(frame(f"gripper_{x}_finger_l_tip").translation, tip_l, atol=1e-9)
        # the point fingers are 2 (q + r) apart, on the gripper's x axis
        assert np.linalg.norm(tip_l - tip_r) == pytest.approx(
            2 * (grippers[name] + cfg.finger_radius), abs=1e-9
        )


def test_zero_pose_numbers(robot):
    """A few absolute numbers of the zero pose (hand composition above, rounded)."""
    frame = _pin_fk(robot, {"right": np.zeros(7), "left": np.zeros(7)}, {"right": 0, "left": 0})
    np.testing.assert_allclose(frame("yumi_link_1_r").translation, [0.05355, -0.0725, 0.41492])
    T_base, _ = hand_fk(RIGHT, np.zeros(7), 0.0, 0.004, 0.05)
    np.testing.assert_allclose(T_base[:3, 3], [0.5685, 0.0059, 0.4146], atol=1e-4)


def test_finger_geometry_matches_config(robot):
    """The URDF tip links sit where config/yumi.yaml's finger radius and length put them."""
    cfg = load_robot_config("yumi")
    for name, arm in robot.arms.items():
        lo, hi = arm.opening_range()
        assert lo == pytest.approx(2 * cfg.finger_radius)
        assert hi == pytest.approx(2 * (0.025 + cfg.finger_radius))
        x = name[0]
        for jaw in ("r", "l"):
            tip = robot.model.frames[robot.model.getFrameId(f"gripper_{x}_finger_{jaw}_tip")]
            np.testing.assert_allclose(
                tip.placement.translation,
                [-cfg.finger_radius, 0.0065, cfg.finger_length],
                atol=1e-12,
            )


def test_mimic_moves_both_jaws(robot):
    q = robot.q_neutral.copy()
    arm = robot.arms["left"]
    openings = []
    for g in (0.0, 0.01, 0.025):
        q[arm.gripper_q_idx] = g
        fingers = robot.fingers_in_grasp(q)
        openings.append(np.linalg.norm(fingers[2] - fingers[3]))
    np.testing.assert_allclose(openings, [0.008, 0.028, 0.058], atol=1e-12)
