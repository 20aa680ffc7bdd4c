"""Verifier and robot layer together: a certified plan becomes a checked YuMi trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from certgrasp_ros.robot.config import load_robot_config
from certgrasp_ros.robot.demo_plans import pinwheel_plan
from certgrasp_ros.robot.joint_trajectory import check_joint_trajectory, plan_joint_trajectory
from certgrasp_ros.robot.planning_constraints import gripper_constraint_data


def test_certified_pinwheel_of_the_square_runs_on_yumi():
    verifier = pytest.importorskip("certgrasp_ros.verifier")
    cfg = load_robot_config("yumi")
    plan = pinwheel_plan(half_size=0.05, finger_radius=cfg.finger_radius, along=0.03)
    cert = verifier.verify_plan(
        [np.asarray(p) for p in plan["object"]["pieces"]],
        plan["finger_radius"],
        np.asarray(plan["waypoints"]),
    )
    assert cert.certified, cert.to_dict()["reasons"]
    # the plan also satisfies what the planner is told about the grippers
    data = gripper_constraint_data(cfg, compute=False)
    for g in data["grippers"]:
        i, j = g["fingers"]
        for w in np.asarray(plan["waypoints"]):
            d = w[j] - w[i]
            yaw = np.arctan2(d[1], d[0])
            assert min(abs(np.angle(np.exp(1j * (yaw - y)))) for y in g["yaw_candidates"]) < 1e-9
            assert g["opening"][0] <= np.linalg.norm(d) <= g["opening"][1]
            assert np.all(g["reach_A"] @ (0.5 * (w[i] + w[j])) <= g["reach_b"])
    plan["certificate"] = cert.to_dict()
    out = plan_joint_trajectory(plan, cfg)
    assert out["certificate"]["certified"]
    summary = check_joint_trajectory(out, cfg)
    assert summary["max_finger_error_m"] < 1e-3 and summary["max_tilt_deg"] < 2.0
