"""The physics twin and the experiment's placement logic, without ROS.

test/data/plans/square_yumi.json is the demo's YuMi plan of the square, made by
`certgrasp plan square --robot yumi --steps 4 --theta 10 --q0=-0.003,0.003,-0.003,0.003,-6,6
--out test/data/plans/square_yumi.json`.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from certgrasp_ros.errors import InputError
from certgrasp_ros.execution.object_check import ObjectVerdict, object_problem
from certgrasp_ros.execution.trajectory import stream_samples, trajectory_from_plan
from certgrasp_ros.experiment.placements import PlacementPlan, compose, relative, score, summary
from certgrasp_ros.mock_hardware import MirrorHardware, TwinHardware, TwinSettings
from certgrasp_ros.robot.joint_trajectory import plan_joint_trajectory
from certgrasp_ros.robot.model import RobotModel

PLAN = Path(__file__).parent / "data" / "plans" / "square_yumi.json"


@pytest.fixture(scope="module")
def plan() -> dict:
    return json.loads(PLAN.read_text())


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel("yumi")


@pytest.fixture(scope="module")
def placement(plan) -> PlacementPlan:
    return PlacementPlan.from_plan(plan)


def drive(robot, pieces, trajectory: dict, start, friction: float = 0.0) -> TwinHardware:
    """Stream a joint trajectory into a fresh twin as the executor does (250 Hz samples,
    simulated time), then hold the last reference for 0.2 s."""
    twin = TwinHardware(robot, pieces, TwinSettings(friction=friction))
    twin.place(start)
    samples = stream_samples(trajectory_from_plan({"joint_trajectory": trajectory}), 250.0)
    names = list(samples.joint_names)
    for t, q in zip(samples.times, samples.positions, strict=True):
        twin.command(names, q, float(t))
        twin.advance(float(t))
    end = float(samples.times[-1])
    for k in range(50):
        twin.advance(end + 0.004 * (k + 1))
    return twin


def test_certified_stream_brings_q0_poses_to_the_goal(plan, robot, placement):
    poses = placement.inside(3, np.random.default_rng(4))
    for q in poses:
        twin = drive(
            robot, plan["object"]["pieces"], plan["joint_trajectory"], compose(placement.goal, q)
        )
        result = score(twin.object_pose(), placement.goal)
        assert result["success"], (q, twin.object_pose(), result)
        assert result["error_l1"] < 0.1


def test_a_trajectory_shifted_by_one_centimetre_is_caught(plan, robot, placement):
    """The broken pipeline the twin is for: joints that put every finger 1 cm off the
    certified paths (IK of the waypoints moved along the grasp frame's x)."""
    shifted = copy.deepcopy(plan)
    shifted["goal"] = [0.01, 0.0, 0.0]
    broken = plan_joint_trajectory(shifted, "yumi")["joint_trajectory"]
    q = placement.inside(1, np.random.default_rng(1))[0]
    twin = drive(robot, plan["object"]["pieces"], broken, compose(placement.goal, q))
    result = score(twin.object_pose(), placement.goal)
    assert not result["success"]
    assert result["translation_mm"] > 2.0


def test_fingers_above_the_object_do_not_touch_it(plan, robot):
    """Only the approach (fingers still up at the approach height): the object stays put."""
    traj = copy.deepcopy(plan["joint_trajectory"])
    traj["points"] = traj["points"][:1]
    twin = TwinHardware(robot, plan["object"]["pieces"])
    twin.place((0.001, -0.002, 0.03))
    names = traj["joint_names"]
    twin.command(names, traj["points"][0]["positions"], 0.0)
    for k in range(100):
        twin.advance(0.004 * k)
    assert np.all(twin.fingers()[:, 2] > 0.03)  # at the approach height
    np.testing.assert_allclose(twin.object_pose(), [0.001, -0.002, 0.03], atol=1e-9)


def test_unknown_joints_park_the_fingers_and_bad_poses_are_refused(plan, robot):
    twin = TwinHardware(robot, plan["object"]["pieces"])
    assert np.all(np.abs(twin.finger_positions()[:, :2]) >= 10.0)
    with pytest.raises(InputError):
        twin.place((math.nan, 0.0, 0.0))
    with pytest.raises(InputError):
        TwinHardware(robot, plan["object"]["pieces"], TwinSettings(friction=-0.1))


def test_moving_means_a_changing_reference(plan, robot):
    twin = TwinHardware(robot, plan["object"]["pieces"])
    names = plan["joint_trajectory"]["joint_names"]
    q = plan["joint_trajectory"]["points"][0]["positions"]
    twin.command(names, q, 1.0)
    assert twin.moving(1.05)
    twin.command(names, q, 1.2)  # the same reference again: a held stream
    assert not twin.moving(1.25)


def test_mirror_reset_puts_every_joint_at_rest():
    mirror = MirrorHardware(["a", "b"], {"a": 0.0, "b": 0.0})
    mirror.command(["a", "b"], [0.1, 0.2], 0.0)
    mirror.command(["a", "b"], [0.2, 0.3], 0.004)
    mirror.reset(["a", "b"], [1.0, -1.0])
    names, pos, vel = mirror.state()
    assert dict(zip(names, pos, strict=True)) == {"a": 1.0, "b": -1.0}
    assert vel == [0.0, 0.0]


def test_placements_inside_lie_in_q0_and_the_camera_box(placement):
    poses = placement.inside(20, np.random.default_rng(0))
    assert poses.shape == (20, 3)
    for q in poses:
        assert placement.in_q0(q)
        assert np.all(q >= placement.box[:, 0]) and np.all(q <= placement.box[:, 1])


def test_placements_outside_are_not_in_q0(placement):
    poses = placement.outside(6)
    assert len(poses) == 6
    assert not any(placement.in_q0(q) for q in poses)
    outside_box = [
        np.any(q < placement.box[:, 0]) or np.any(q > placement.box[:, 1]) for q in poses
    ]
    assert all(outside_box)


def test_compose_and_relative_invert_each_other():
    a, b = np.array([0.1, -0.2, 0.7]), np.array([0.03, 0.01, -0.2])
    np.testing.assert_allclose(relative(a, compose(a, b)), b, atol=1e-12)


def test_summary_counts_refused_inside_placements_as_failures():
    runs = [
        {"kind": "inside", "executed": True, "success": True, "error_l1": 0.01},
        {"kind": "inside", "executed": False, "success": False, "error_l1": None},
        {"kind": "outside", "executed": False, "success": True, "error_l1": None},
    ]
    out = summary("square", 10.0, 0.0, runs)
    assert out["success_rate"] == 0.5
    assert out["median_error_l1"] == 0.01
    assert (out["outside_refused"], out["outside"]) == (1, 1)


@pytest.mark.parametrize(
    ("required", "publishers", "verdict", "cert", "now", "expect"),
    [
        (True, 0, None, 1.0, 2.0, ""),  # nobody judges the object: the rule stays out
        (False, 1, ObjectVerdict(False, 1.5), 1.0, 2.0, ""),
        (True, 1, None, 1.0, 2.0, "no /object_in_q0 verdict"),
        (True, 1, ObjectVerdict(True, 0.5), 1.0, 2.0, "no /object_in_q0 verdict"),  # older plan
        (True, 1, ObjectVerdict(True, 1.5), 1.0, 20.0, "s old"),
        (True, 1, ObjectVerdict(False, 1.5), 1.0, 2.0, "not in the certified Q0"),
        (True, 1, ObjectVerdict(True, 1.5), 1.0, 2.0, ""),
    ],
)
def test_object_rule(required, publishers, verdict, cert, now, expect):
    problem = object_problem(required, publishers, verdict, cert, now, 10.0)
    assert (expect in problem) if expect else problem == ""
