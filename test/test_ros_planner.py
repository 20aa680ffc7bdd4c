"""Planner node on a real graph: /plan_grasp with precomputed plan files (re-verified),
latched outputs, parameter validation at run time, and a flood of requests while busy."""

from __future__ import annotations

import threading

import pytest
from conftest import YUMI_JOINTS, set_remote_parameters, wait_for
from diagnostic_msgs.msg import DiagnosticArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg
from visualization_msgs.msg import MarkerArray

from certgrasp_ros.nodes.node_support import LATCHED_QOS
from certgrasp_ros.ros_messages import status_values

pytestmark = pytest.mark.ros

NODE = "certgrasp_planner"


def test_plan_file_is_reverified_and_published_latched(probe, node_procs, plan_files, tmp_path):
    planner = node_procs(
        "planner_node", {"plan_file": str(plan_files["certified"]), "output_dir": str(tmp_path)}
    )
    answer = probe.call(Trigger, "/plan_grasp", timeout=120)
    assert answer.success, answer.message
    assert answer.message.startswith("certified grasp of square: loaded and re-verified")
    assert "Q0 theta in [-3.5, 3.5] deg" in answer.message  # the fixture plan's Q0
    # subscribers that join after the answer still get the plan (transient local)
    for msg_type, topic in (
        (JointTrajectoryMsg, "/certified_grasp/joint_trajectory"),
        (MarkerArray, "/certified_grasp/markers"),
        (DiagnosticArray, "/certified_grasp/certificate"),
    ):
        probe.subscribe(msg_type, topic, LATCHED_QOS)
    traj = wait_for(lambda: probe.latest("/certified_grasp/joint_trajectory"), 30, "trajectory")
    markers = wait_for(lambda: probe.latest("/certified_grasp/markers"), 30, "markers")
    cert = wait_for(lambda: probe.latest("/certified_grasp/certificate"), 30, "certificate")
    assert list(traj.joint_names) == YUMI_JOINTS and len(traj.points) == 65
    assert traj.header.stamp == cert.header.stamp == markers.markers[1].header.stamp
    values = status_values(cert)
    assert values["certificate.certified"] == "true" and values["object"] == "square"
    assert values["certificate.q0.theta_range_deg"] == "[-3.5, 3.5]"
    spaces = {m.ns for m in markers.markers}
    assert {"object", "finger_paths", "q0"} <= spaces
    assert markers.markers[1].header.frame_id == "yumi_base_link"

    # a box of initial poses (q0_box) is checked on the loaded plan's Q0 too
    box = "-0.0002,0.0002,-0.0002,0.0002,-1,1"
    assert set_remote_parameters(probe, NODE, {"q0_box": box})[0].successful
    held = probe.call(Trigger, "/plan_grasp", timeout=120)
    assert held.success, held.message
    assert "holding the requested box x [-0.2, 0.2] mm, y [-0.2, 0.2] mm, θ [-1, 1]°" in (
        held.message
    )
    assert set_remote_parameters(probe, NODE, {"q0_box": "-0.02,0.02,-0.02,0.02,-1,1"})[
        0
    ].successful
    missed = probe.call(Trigger, "/plan_grasp", timeout=120)
    assert not missed.success
    assert missed.message.endswith(
        "the certified initial set Q0 does not contain the "
        "requested box x [-20, 20] mm, y [-20, 20] mm, θ [-1, 1]°"
    )
    assert set_remote_parameters(probe, NODE, {"q0_box": ""})[0].successful

    # an uncertified plan file: refused with the verifier's reason, nothing new latched
    results = set_remote_parameters(probe, NODE, {"plan_file": str(plan_files["uncertified"])})
    assert results[0].successful
    refused = probe.call(Trigger, "/plan_grasp", timeout=120)
    assert not refused.success
    assert refused.message.startswith(
        "plan file not certified by the verifier: the goal pose is not "
        "enclosed at t = 1: the object can escape (not caged); the joint trajectory does "
        "not follow the certified finger paths: "
    )
    assert planner.alive()


def test_malformed_parameters_are_rejected_with_a_reason(probe, node_procs, plan_files):
    planner = node_procs("planner_node", {"plan_file": str(plan_files["certified"])})
    cases = [
        ({"solver": "cplex"}, "solver must be one of highs, gurobi, bonmin, got 'cplex'"),
        ({"steps": 100}, "steps"),
        ({"theta_range_deg": -5.0}, "theta_range_deg"),
        ({"steps": "five"}, "Wrong parameter type, expected 'Type.INTEGER'"),
        ({"object": "no_such_object"}, "object 'no_such_object'"),
        (
            {"plan_file": "/nonexistent/plan.json"},
            "plan_file /nonexistent/plan.json does not exist",
        ),
        ({"robot": "baxter"}, "read-only"),
        ({"q0_box": "0.01,0.02"}, "q0_box: --q0 '0.01,0.02': expected six numbers"),
        ({"q0_box": "0.001,0.002,-0.001,0.001,-1,1"}, "q0_box: the Q0 box must contain the goal"),
    ]
    for values, needle in cases:
        (result,) = set_remote_parameters(probe, NODE, values)
        assert not result.successful, values
        assert needle in result.reason, (values, result.reason)
    ok = set_remote_parameters(probe, NODE, {"steps": 7, "solver": "bonmin"})
    assert all(r.successful for r in ok)
    assert planner.alive()
    answer = probe.call(Trigger, "/plan_grasp", timeout=120)
    assert answer.success, answer.message


def test_flood_of_requests_while_planning_gets_busy(probe, node_procs, plan_files):
    node_procs("planner_node", {"plan_file": str(plan_files["long"])})  # ~3 s to verify
    probe.call(Trigger, "/plan_grasp", timeout=120)  # warm: the first call works
    answers: list = []

    def ask():
        answers.append(probe.call(Trigger, "/plan_grasp", timeout=180))

    threads = [threading.Thread(target=ask) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=200)
    assert len(answers) == 8
    busy = [a for a in answers if not a.success]
    assert busy, "no request was refused while planning"
    assert all(a.message.startswith("busy: planning since") for a in busy)
    assert any(a.success for a in answers)


def test_bad_startup_parameters_exit_with_one_line(node_procs, tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text("certgrasp_planner:\n  ros__parameters:\n    solver: cplex\n")
    proc = node_procs("planner_node", extra_args=["--params-file", str(params)])
    proc.proc.wait(timeout=60)
    assert proc.proc.returncode == 2
    lines = [ln for ln in proc.output().splitlines() if ln.strip()]
    assert lines == [
        "certgrasp_planner: error: solver must be one of highs, gurobi, bonmin, got 'cplex'"
    ]


def test_time_limit_bounds_a_real_planning_call(probe, node_procs):
    """Real planning of T at one range with a 1 s limit + 1 s grace: the call returns
    (refused or not certified), the node stays up, and the next call is served again."""
    planner = node_procs(
        "planner_node",
        {"object": "T", "theta_range_deg": 22.5, "time_limit_s": 1.0, "time_limit_grace_s": 1.0},
    )
    answer = probe.call(Trigger, "/plan_grasp", timeout=120)
    assert not answer.success
    assert "did not finish within 2 s" in answer.message or answer.message.startswith(
        "not certified"
    ), answer.message
    assert planner.alive()
    again = probe.call(Trigger, "/plan_grasp", timeout=120)
    assert not again.success and not again.message.startswith("busy")


def test_default_range_plans_the_widest_that_certifies(probe, node_procs, tmp_path):
    """theta_range_deg is 0 by default: the square on YuMi with 4 steps is infeasible at
    +-22.5 deg, so the answer is a narrower certified plan that names the wider failures."""
    node_procs("planner_node", {"object": "square", "steps": 4, "output_dir": str(tmp_path)})
    answer = probe.call(Trigger, "/plan_grasp", timeout=300)
    assert answer.success, answer.message
    assert answer.message.startswith("certified grasp of square")
    assert "not certified at ±22.5°" in answer.message
