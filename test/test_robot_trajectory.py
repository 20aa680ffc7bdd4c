"""Joint trajectories from finger plans: checks pass on a feasible plan and fail with reasons."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from certgrasp_ros.errors import InputError
from certgrasp_ros.paths import urdf_path
from certgrasp_ros.robot.config import load_robot_config
from certgrasp_ros.robot.demo_plans import squeeze_plan
from certgrasp_ros.robot.errors import KinematicsError
from certgrasp_ros.robot.joint_trajectory import (
    check_joint_trajectory,
    footprint,
    plan_joint_trajectory,
)


@pytest.fixture(scope="module")
def cfg():
    return load_robot_config("yumi")


@pytest.fixture(scope="module")
def result(cfg):
    return plan_joint_trajectory(squeeze_plan(finger_radius=cfg.finger_radius), cfg)


def _model_fk(names, positions):
    """Fingers and gripper axes straight from the URDF (own model, no RobotModel helpers)."""
    model = pin.buildModelFromUrdf(str(urdf_path("yumi.urdf")), True)
    data = model.createData()
    q = pin.neutral(model)
    for name, value in zip(names, positions, strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    return model, data


def test_output_has_the_contract_fields(result, cfg):
    jt = result["joint_trajectory"]
    names = jt["joint_names"]
    assert len(names) == 16 and len(set(names)) == 16
    assert names[-2:] == ["gripper_r_joint", "gripper_l_joint"]
    assert all(len(p["positions"]) == 16 for p in jt["points"])
    times = [p["time_from_start"] for p in jt["points"]]
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    assert result["grasp_frame"] == {"xyz": list(cfg.grasp_xyz), "rpy": list(cfg.grasp_rpy)}
    assert result["finger_links"] == [
        "gripper_r_finger_r_tip",
        "gripper_r_finger_l_tip",
        "gripper_l_finger_r_tip",
        "gripper_l_finger_l_tip",
    ]
    assert result["robot"] == "yumi"
    assert "waypoints" in result and "joint_trajectory" not in squeeze_plan(finger_radius=0.004)


def test_waypoints_reproduced_by_urdf_fk(result, cfg):
    """Every plan waypoint is hit (in order) by some trajectory point within 1 mm, with the
    gripper z axes vertical within 2 deg, computed from the URDF independently."""
    jt = result["joint_trajectory"]
    grasp = pin.SE3(pin.rpy.rpyToMatrix(*cfg.grasp_rpy), np.array(cfg.grasp_xyz))
    per_point = []
    for point in jt["points"]:
        model, data = _model_fk(jt["joint_names"], point["positions"])
        tips = np.array(
            [
                grasp.actInv(data.oMf[model.getFrameId(f)].translation)
                for f in result["finger_links"]
            ]
        )
        tilt = [
            np.degrees(np.arccos(-data.oMf[model.getFrameId(g)].rotation[2, 2]))
            for g in ("gripper_r_base", "gripper_l_base")
        ]
        per_point.append((tips, max(tilt)))
    assert max(t for _, t in per_point) < 2.0
    k = 0
    for w in np.asarray(result["waypoints"]):
        planned = np.column_stack([w, np.zeros(len(w))])

        def err(i, planned=planned):
            return np.max(np.linalg.norm(per_point[i][0] - planned, axis=1))

        while k < len(per_point) and err(k) > 1e-3:
            k += 1
        assert k < len(per_point), "a waypoint is never reached"
    first, last = per_point[0][0], per_point[-1][0]
    np.testing.assert_allclose(first[:, 2], cfg.approach_height, atol=1e-3)  # from above
    np.testing.assert_allclose(last[:, 2], cfg.approach_height, atol=1e-3)  # retreat


def test_limits_and_velocities_respected(result, cfg):
    jt = result["joint_trajectory"]
    model = pin.buildModelFromUrdf(str(urdf_path("yumi.urdf")), True)
    ids = [model.joints[model.getJointId(n)] for n in jt["joint_names"]]
    lower = np.array([model.lowerPositionLimit[j.idx_q] for j in ids])
    upper = np.array([model.upperPositionLimit[j.idx_q] for j in ids])
    vmax = cfg.velocity_scale * np.array([model.velocityLimit[j.idx_v] for j in ids])
    q = np.array([p["positions"] for p in jt["points"]])
    t = np.array([p["time_from_start"] for p in jt["points"]])
    assert np.all(q >= lower) and np.all(q <= upper)
    speed = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
    assert np.all(speed <= vmax * (1 + 1e-9))
    assert np.max(speed / vmax) > 0.5  # and the timing is not absurdly slow


def test_recheck_of_the_returned_trajectory_passes(result, cfg):
    summary = check_joint_trajectory(result, cfg)
    assert summary["max_finger_error_m"] < 1e-3 and summary["max_tilt_deg"] < 2.0


def test_recheck_catches_a_corrupted_point(result, cfg):
    bad = copy.deepcopy(result)
    mid = len(bad["joint_trajectory"]["points"]) // 2
    bad["joint_trajectory"]["points"][mid]["positions"][3] += 0.02  # yumi_joint_3_r
    with pytest.raises(KinematicsError, match="mm"):
        check_joint_trajectory(bad, cfg)


def test_recheck_catches_too_fast_timing(result, cfg):
    bad = copy.deepcopy(result)
    for p in bad["joint_trajectory"]["points"]:
        p["time_from_start"] *= 0.5
    with pytest.raises(KinematicsError, match="above its limit"):
        check_joint_trajectory(bad, cfg)


def test_out_of_reach_waypoint_is_refused_with_reason(cfg):
    plan = squeeze_plan(finger_radius=cfg.finger_radius)
    plan["waypoints"][-1] = (np.asarray(plan["waypoints"][-1]) + [0.6, 0.0]).tolist()
    with pytest.raises(KinematicsError, match=r"arm cannot reach gripper centre") as info:
        plan_joint_trajectory(plan, cfg)
    assert "waypoint 3" in str(info.value) and "waypoint 4" in str(info.value)


def test_opening_beyond_the_stroke_is_refused(cfg):
    plan = squeeze_plan(finger_radius=cfg.finger_radius, half_opening=(0.035, 0.03))
    with pytest.raises(KinematicsError, match=r"fingers 0 and 1 are 70.0 mm apart, outside"):
        plan_joint_trajectory(plan, cfg)


def _final_gap(cfg, g: float) -> tuple[dict, float]:
    """The squeeze plan ending 2 g apart in y, and its footprints' distance at the end,
    computed here from the footprint polygon (the robot's collision hull seen from above)."""
    from certgrasp_ros.robot.footprint import footprint_polygon
    from certgrasp_ros.robot.model import RobotModel

    plan = squeeze_plan(finger_radius=cfg.finger_radius, gap=(0.07, g))
    polygon = footprint_polygon(RobotModel(cfg))
    last = np.asarray(plan["waypoints"][-1])
    hands = [footprint(last[0], last[1], polygon), footprint(last[2], last[3], polygon)]
    return plan, hands[0].distance(hands[1])


def test_hands_too_close_is_refused(cfg):
    """Both hands close along x, 2 g apart in y: 3 mm between their footprints at the last
    waypoint, under the 5 mm."""
    plan, gap = _final_gap(cfg, 0.04)
    plan, _ = _final_gap(cfg, 0.04 + 0.5 * (0.003 - gap))
    with pytest.raises(
        KinematicsError,
        match=r"waypoint 4: the grippers' footprints are 3.0 mm apart, less than "
        r"hand_clearance 5.0 mm",
    ):
        plan_joint_trajectory(plan, cfg)


def test_hands_side_by_side_with_their_footprints_apart_pass(cfg):
    """10 mm between the footprints at the last waypoint is enough."""
    _, gap = _final_gap(cfg, 0.04)
    plan, _ = _final_gap(cfg, 0.04 + 0.5 * (0.010 - gap))
    out = plan_joint_trajectory(plan, cfg)
    assert out["kinematics"]["min_hand_gap_m"] == pytest.approx(0.010, abs=5e-4)  # FK vs plan
    assert out["kinematics"]["min_link_distance_m"] > 0


def test_arms_crossing_over_the_object_collide(cfg):
    """The same squeeze with the hands swapped (the right hand on the left): the forearms
    cross and the check names the two links that overlap."""
    plan = squeeze_plan(finger_radius=cfg.finger_radius, rotation=np.pi)
    with pytest.raises(
        KinematicsError,
        match=r"yumi_link_\d_r:link_\d and yumi_link_\d_l:link_\d "
        r"overlap by \d+\.\d mm",
    ):
        plan_joint_trajectory(plan, cfg)


def test_finger_radius_mismatch_is_refused(cfg):
    with pytest.raises(KinematicsError, match="finger radius"):
        plan_joint_trajectory(squeeze_plan(finger_radius=0.006), cfg)


def test_malformed_waypoints_are_input_errors(cfg):
    with pytest.raises(InputError, match="fingers"):
        plan_joint_trajectory({"waypoints": [[[0, 0], [0, 0], [0, 0]]]}, cfg)
    with pytest.raises(InputError, match="shape"):
        plan_joint_trajectory({"waypoints": [[0, 0]]}, cfg)


def test_move_from_the_ready_posture(result, cfg):
    from certgrasp_ros.robot.joint_trajectory import velocity_limits
    from certgrasp_ros.robot.model import RobotModel
    from certgrasp_ros.robot.start_motion import prepend_move_from, ready_positions

    ready = ready_positions(cfg)
    jt = result["joint_trajectory"]
    assert list(ready) == jt["joint_names"]
    moved = prepend_move_from(jt, ready, cfg)
    q = np.array([p["positions"] for p in moved["points"]])
    t = np.array([p["time_from_start"] for p in moved["points"]])
    np.testing.assert_allclose(q[0], list(ready.values()))
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    vmax = velocity_limits(RobotModel(cfg))
    assert np.all(np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None] <= vmax * (1 + 1e-9))
    tail = moved["points"][-len(jt["points"]) :]
    shift = tail[0]["time_from_start"]
    assert shift > 0
    for a, b in zip(tail, jt["points"], strict=True):
        assert a["positions"] == b["positions"]
        assert a["time_from_start"] == pytest.approx(b["time_from_start"] + shift)
    with pytest.raises(InputError, match="lacks joints"):
        prepend_move_from(jt, {"yumi_joint_1_r": 0.0}, cfg)


def test_goal_pose_moves_the_waypoints(result, cfg):
    """Waypoints are in the goal frame: the same grasp-frame fingers written relative to a
    goal (x, y, yaw) give the same joint trajectory."""
    goal = np.array([0.03, -0.02, 0.4])
    c, s = np.cos(goal[2]), np.sin(goal[2])
    rot = np.array([[c, -s], [s, c]])
    plan = squeeze_plan(finger_radius=cfg.finger_radius)
    plan["waypoints"] = ((np.asarray(plan["waypoints"]) - goal[:2]) @ rot).tolist()
    plan["goal"] = goal.tolist()
    moved = plan_joint_trajectory(plan, cfg)
    a = np.array([p["positions"] for p in moved["joint_trajectory"]["points"]])
    b = np.array([p["positions"] for p in result["joint_trajectory"]["points"]])
    np.testing.assert_allclose(a, b, atol=1e-6)
    check_joint_trajectory(moved, cfg)
    with pytest.raises(InputError, match="goal"):
        plan_joint_trajectory({**plan, "goal": [0.0, 0.0]}, cfg)


def _hand_gap(grippers, yaws, centres) -> float:
    """Distance between the two grippers' footprints (the trajectory check's polygons)."""
    hands = []
    for g, yaw, c in zip(grippers, yaws, centres, strict=True):
        u = 0.01 * np.array([np.cos(yaw), np.sin(yaw)])
        hands.append(footprint(c - u, c + u, g["footprint"]))
    return hands[0].distance(hands[1])


def test_random_plans_inside_the_planner_constraints_pass(cfg):
    """Plans that satisfy what gripper_constraints tells the planner (centres in the reach
    regions, yaw candidates, openings, hand distance) get valid trajectories."""
    from certgrasp_ros.robot.planning_constraints import gripper_constraint_data

    data = gripper_constraint_data(cfg, compute=False)
    # the planar constraints alone: no 3-D link collisions, the same footprint polygon
    cfg = dataclasses.replace(
        cfg, collision=None, gripper_footprint=data["grippers"][0]["footprint"]
    )
    rng = np.random.default_rng(11)

    def centre_in(g):
        while True:
            c = rng.uniform([-0.3, -0.5], [0.35, 0.5])
            if np.all(g["reach_A"] @ c <= g["reach_b"]):
                return c

    done = 0
    while done < 3:
        gs = data["grippers"]
        c0 = [centre_in(g) for g in gs]
        c1 = [c + rng.uniform(-0.04, 0.04, 2) for c in c0]
        if not all(np.all(g["reach_A"] @ c <= g["reach_b"]) for g, c in zip(gs, c1, strict=True)):
            continue
        yaws = [rng.choice(g["yaw_candidates"]) for g in gs]
        if (
            min(
                _hand_gap(gs, yaws, [(1 - s) * a + s * b for a, b in zip(c0, c1, strict=True)])
                for s in np.linspace(0, 1, 11)
            )
            < data["hand_clearance"]
        ):
            continue
        widths = [rng.uniform(*g["opening"], size=2) for g in gs]
        waypoints = []
        for s in np.linspace(0.0, 1.0, 5):
            fingers = [None] * 4
            for g, yaw, a, b, w in zip(gs, yaws, c0, c1, widths, strict=True):
                c = (1 - s) * a + s * b
                half = 0.5 * ((1 - s) * w[0] + s * w[1]) * np.array([np.cos(yaw), np.sin(yaw)])
                i, j = g["fingers"]
                fingers[i], fingers[j] = (c - half).tolist(), (c + half).tolist()
            waypoints.append(fingers)
        out = plan_joint_trajectory(
            {"finger_radius": cfg.finger_radius, "waypoints": waypoints}, cfg
        )
        assert out["kinematics"]["max_finger_error_m"] < 1e-3
        done += 1


def test_plan_footprints_follow_the_fingers(result, cfg):
    """What `show` draws of a robot plan: each gripper's footprint around its two fingers,
    turned with them, apart from the other's by at least the trajectory check's clearance."""
    from shapely.geometry import Point, Polygon

    from certgrasp_ros.robot.footprint import plan_footprints

    plan = {**result, "robot": "yumi"}
    hands = plan_footprints(plan)
    assert len(hands) == len(plan["waypoints"])
    for fingers, (right, left) in zip(np.asarray(plan["waypoints"]), hands, strict=True):
        assert Polygon(right).contains(Point(*(0.5 * (fingers[0] + fingers[1]))))
        assert Polygon(left).contains(Point(*(0.5 * (fingers[2] + fingers[3]))))
        assert Polygon(right).distance(Polygon(left)) >= cfg.hand_clearance - 1e-9
