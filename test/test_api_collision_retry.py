"""A certified plan whose arms collide is planned again with the hands side by side."""

from __future__ import annotations

import math
from types import SimpleNamespace

import certgrasp_ros.planner as planner
from certgrasp_ros import api
from certgrasp_ros.planner import PlanOptions
from certgrasp_ros.planner.gripper_constraints import GripperConstraints


def _fake_planner(monkeypatch, trajectory_failures):
    """plan_grasp always certifies; the joint trajectory fails as listed, call by call."""
    seen = []

    def plan_grasp(obj, options):
        seen.append(options.gripper_constraints.directions)
        return SimpleNamespace(
            certified=True, reason="", attempts=[1], plan_dict=lambda obj: {"waypoints": []}
        )

    failures = iter(trajectory_failures)
    monkeypatch.setattr(planner, "plan_grasp", plan_grasp)
    monkeypatch.setattr(api, "add_joint_trajectory", lambda plan, name: next(failures))
    monkeypatch.setattr(api, "certify_joint_trajectory", lambda plan: None)
    return seen


def _options():
    dirs = (math.pi / 4, math.pi / 2, 3 * math.pi / 4)
    return PlanOptions(gripper_constraints=GripperConstraints((), 0.005, dirs))


def test_colliding_arms_are_planned_again_side_by_side(monkeypatch):
    seen = _fake_planner(monkeypatch, [api.Collision("link 5 and link 6 overlap"), None])
    out = api.plan_range("square", _options(), 15.0, "yumi")
    assert out.certified
    assert seen == [(math.pi / 4, math.pi / 2, 3 * math.pi / 4), (math.pi / 2,)]


def test_other_trajectory_failures_are_not_retried(monkeypatch):
    seen = _fake_planner(monkeypatch, ["joint yumi_joint_2_r beyond its limit"])
    out = api.plan_range("square", _options(), 15.0, "yumi")
    assert not out.certified and "beyond its limit" in out.reason
    assert len(seen) == 1


def test_a_retry_that_fails_too_reports_the_first_reason(monkeypatch):
    seen = _fake_planner(
        monkeypatch,
        [api.Collision("link 5 and link 6 overlap"), api.Collision("link 4 and link 6 overlap")],
    )
    out = api.plan_range("square", _options(), 15.0, "yumi")
    assert not out.certified and "link 5 and link 6 overlap" in out.reason
    assert len(seen) == 2
