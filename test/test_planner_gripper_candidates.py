"""Gripper-aware final grasps: the contacts a parallel-jaw robot can hold, and a robot plan
of the square that the verifier certifies and the YuMi trajectory checks accept."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner.candidates import grasp_candidates, torque_rows
from certgrasp_ros.planner.gripper_candidates import (
    contacts,
    gripper_grasp_candidates,
    gripper_violation,
    rotations,
)
from certgrasp_ros.planner.object_model import CM, build_object_model
from certgrasp_ros.robot.planning_constraints import gripper_constraint_data, gripper_constraints

RADIUS = 0.004  # YuMi's finger radius


def holdable(points_m: np.ndarray, data: dict, tol: float = 1e-7) -> bool:
    """The robot's own data, checked directly: the opening within the stroke at whatever yaw
    the fingers give (the wrist turns), the centre in reach, the footprints (polygons at that
    yaw) apart."""
    from certgrasp_ros.robot.joint_trajectory import footprint

    hands = []
    for g in data["grippers"]:
        i, j = g["fingers"]
        d = points_m[j] - points_m[i]
        if not g["opening"][0] - tol <= np.linalg.norm(d) <= g["opening"][1] + tol:
            return False
        c = 0.5 * (points_m[i] + points_m[j])
        if np.any(g["reach_A"] @ c > g["reach_b"] + tol):
            return False
        hands.append(footprint(points_m[i], points_m[j], g["footprint"]))
    return hands[0].distance(hands[1]) >= data["hand_clearance"] - tol


@pytest.fixture(scope="module")
def yumi():
    return gripper_constraints("yumi"), gripper_constraint_data("yumi")


def candidates_for(name: str, gc):
    om = build_object_model(load_object(name), RADIUS)
    gap = 2 * RADIUS * CM + 0.2
    free = grasp_candidates(om.facets, 4, gap)
    return om, free, gripper_grasp_candidates(om, free, gc, gap)


@pytest.mark.parametrize("name", ["square", "T"])
@pytest.mark.slow
def test_candidates_are_holdable_form_closure_grasps(name, yumi):
    gc, data = yumi
    om, free, cands = candidates_for(name, gc)
    assert cands, f"no gripper-holdable final grasp of {name}"
    assert [c.margin for c in cands] == sorted((c.margin for c in cands), reverse=True)
    for c in cands:
        pts = contacts(om.facets, c.facets, c.rho)
        assert holdable(pts / CM, data), (c.facets, pts)
        assert gripper_violation(pts, gc) < 1e-7
        assert np.all((c.rho >= 0.08 - 1e-9) & (c.rho <= 0.92 + 1e-9))
        # the recorded margin is the form-closure margin of these contacts
        tau = np.array(
            [
                torque_rows(om.facets[j])[0] + torque_rows(om.facets[j])[1] * r
                for j, r in zip(c.facets, c.rho, strict=True)
            ]
        )
        assert tau @ c.positive_ray >= c.margin - 1e-6 > 0
        assert tau @ c.negative_ray <= -c.margin + 1e-6
        assert c.margin <= max(f.margin for f in free) + 1e-9
        assert sorted(c.facets) in [sorted(f.facets) for f in free]


def test_the_free_finger_best_grasp_is_not_holdable(yumi):
    """Why this module exists: the widest-margin grasp spreads the fingers beyond a jaw."""
    gc, data = yumi
    om, free, _ = candidates_for("square", gc)
    best = free[0]
    for tup in rotations(best.facets):
        assert not holdable(contacts(om.facets, tup, best.rho) / CM, data)


def test_a_gripper_that_cannot_span_a_corner_gives_no_candidates(yumi):
    gc, _ = yumi
    narrow = dataclasses.replace(
        gc, grippers=tuple(dataclasses.replace(g, opening=(0.009, 0.012)) for g in gc.grippers)
    )
    _, _, cands = candidates_for("square", narrow)
    assert cands == []


def test_rotations_keep_shared_facets_inside_the_tuple():
    assert rotations((0, 1, 2, 3)) == [(0, 1, 2, 3), (1, 2, 3, 0), (2, 3, 0, 1), (3, 0, 1, 2)]
    assert rotations((0, 0, 1, 2)) == [(0, 0, 1, 2), (1, 2, 0, 0), (2, 0, 0, 1)]


@pytest.mark.slow
def test_square_robot_plan_is_certified_and_runs_on_yumi(tmp_path):
    from certgrasp_ros.plan_file import load_plan
    from certgrasp_ros.robot.joint_trajectory import check_joint_trajectory
    from certgrasp_ros.verifier import verify_plan

    out = tmp_path / "square_yumi.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "certgrasp_ros.cli.main",
            "plan",
            "square",
            "--robot",
            "yumi",
            "--theta",
            "10",
            "--steps",
            "4",
            "--out",
            str(out),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert json.loads(proc.stdout)["certified"] is True
    plan = load_plan(out)
    cert = verify_plan(plan["object"]["pieces"], plan["finger_radius"], plan["waypoints"])
    assert cert.certified, cert.to_dict()["reasons"]
    data = gripper_constraint_data("yumi")
    for w in np.asarray(plan["waypoints"]):
        assert holdable(w, data, tol=1e-6)
    summary = check_joint_trajectory(plan, "yumi")
    assert summary["max_finger_error_m"] < 1e-3
    assert plan["kinematics"]["max_finger_error_m"] < 1e-3


@pytest.mark.slow
def test_no_holdable_final_grasp_is_said_so():
    """rpg04's form-closure grasps all spread the fingers beyond what two YuMi hands can
    hold: the planner says that it is the grippers, not the object's facets."""
    import math

    from certgrasp_ros.planner import PlanOptions, plan_grasp

    result = plan_grasp(
        load_object("rpg04"),
        PlanOptions(
            theta=math.radians(15), time_limit=30, gripper_constraints=gripper_constraints("yumi")
        ),
    )
    assert not result.certified and not result.attempts
    assert "grippers can hold" in result.reason
