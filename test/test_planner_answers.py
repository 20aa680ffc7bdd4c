"""Which trajectory the planner returns: the polished one, else the MILP's own when only
that one passes the verifier; never one the verifier rejected."""

from __future__ import annotations

import math

import numpy as np
import pytest

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner import PlanOptions, plan_grasp, trajectory_cost
from certgrasp_ros.planner import attempt as attempt_module
from certgrasp_ros.verifier import verify_plan

# rpg01 at +-15 deg: its first MILP answer passes the verifier before and after the polish
# (the square's MILP answers do not: their caging components split between slices).
OPTIONS = dict(theta=math.radians(15.0), time_limit=60.0, workers=1)


def reject_polished(monkeypatch, also_raw: bool = False) -> list[np.ndarray]:
    """Make the verifier reject every attempt's first (polished) answer; returns the
    trajectories it was shown."""
    real = attempt_module._verify
    shown: list[np.ndarray] = []

    def verify(obj, radius, waypoints, options):
        shown.append(np.array(waypoints))
        if len(shown) % 2 == 1 or also_raw:
            return {"certified": False, "reasons": ["rejected by the test"]}
        return real(obj, radius, waypoints, options)

    monkeypatch.setattr(attempt_module, "_verify", verify)
    return shown


@pytest.mark.slow
def test_a_rejected_polish_falls_back_to_the_milp_answer_if_the_verifier_takes_it(monkeypatch):
    obj = load_object("rpg01")
    polished = plan_grasp(obj, PlanOptions(**OPTIONS))
    assert polished.certified and polished.solver["trajectory"] == "qp"
    shown = reject_polished(monkeypatch)
    res = plan_grasp(obj, PlanOptions(**OPTIONS))
    assert res.certified and res.solver["trajectory"] == "milp"
    assert np.allclose(shown[0], polished.waypoints)  # the polish was shown first
    assert np.allclose(shown[1], res.waypoints)
    assert res.solver["cost"] == pytest.approx(trajectory_cost(res.waypoints), rel=1e-12)
    assert res.solver["cost"] >= polished.solver["cost"] - 1e-15  # the QP's is the least
    cert = verify_plan(
        [np.asarray(p) for p in obj.pieces], res.finger_radius, res.waypoints.tolist()
    )
    assert cert.certified and res.certificate["certified"]


@pytest.mark.slow
def test_nothing_is_certified_when_the_verifier_rejects_both_answers(monkeypatch):
    reject_polished(monkeypatch, also_raw=True)
    res = plan_grasp(load_object("rpg01"), PlanOptions(**{**OPTIONS, "time_limit": 5.0}))
    assert not res.certified
    assert "rejected by the verifier" in res.reason and "rejected by the test" in res.reason
