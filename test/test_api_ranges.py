"""Which rotation ranges `api.plan` tries, and which answer it keeps (plain Python; each
range's planning is replaced by a fake that certifies at and below a given range)."""

from __future__ import annotations

import pytest

from certgrasp_ros import api
from certgrasp_ros.api import WIDEST_FIRST, PlanOutcome, ranges_to_try
from certgrasp_ros.errors import InputError
from certgrasp_ros.planner import PlanOptions


def test_a_named_range_is_the_only_one_tried():
    assert ranges_to_try(15.0) == [15.0]
    assert ranges_to_try(30.0, (-0.001, 0.001, -0.001, 0.001, -20.0, 20.0)) == [30.0]


def test_unnamed_ranges_go_widest_first_and_never_below_the_box():
    assert ranges_to_try(None) == list(WIDEST_FIRST)
    assert list(WIDEST_FIRST) == sorted(WIDEST_FIRST, reverse=True)
    box = (-0.001, 0.001, -0.001, 0.001, -13.0, 5.0)
    assert ranges_to_try(None, box) == [t for t in WIDEST_FIRST if t >= 13.0]
    with pytest.raises(InputError, match="name a range"):
        ranges_to_try(None, (-0.001, 0.001, -0.001, 0.001, -30.0, 5.0))


def fake_planner(monkeypatch, certifies_at: float | None = None, mip_posed: bool = True):
    """Replace `api.plan_range` by one that certifies at and below `certifies_at`; returns
    the ranges it was asked for."""
    asked: list[float] = []

    def plan_range(obj, options, theta_deg, robot=None, goal=None) -> PlanOutcome:
        asked.append(theta_deg)
        ok = certifies_at is not None and theta_deg <= certifies_at
        return PlanOutcome(
            ok,
            "" if ok else f"infeasible at {theta_deg:g}",
            theta_deg,
            mip_posed,
            result=None,
            plan={"theta": theta_deg},
        )

    monkeypatch.setattr(api, "plan_range", plan_range)
    return asked


def test_the_widest_certified_range_is_kept_and_the_wider_failures_are_named(monkeypatch):
    asked = fake_planner(monkeypatch, certifies_at=12.5)
    out = api.plan("square")
    assert out.certified and out.theta_deg == 12.5 and out.plan == {"theta": 12.5}
    assert asked == [22.5, 17.5, 12.5]  # nothing narrower once one certifies
    assert out.wider_failures == [
        {"theta_deg": 22.5, "reason": "infeasible at 22.5"},
        {"theta_deg": 17.5, "reason": "infeasible at 17.5"},
    ]


def test_when_nothing_certifies_the_narrowest_answer_is_returned_with_the_others(monkeypatch):
    asked = fake_planner(monkeypatch, certifies_at=None)
    box = (-0.001, 0.001, -0.001, 0.001, -10.0, 10.0)  # leaves out ±7.5°
    out = api.plan("square", PlanOptions(q0_box=box))
    assert not out.certified and out.theta_deg == 12.5 and asked == [22.5, 17.5, 12.5]
    assert out.reason == "infeasible at 12.5"
    assert [f["theta_deg"] for f in out.wider_failures] == [22.5, 17.5]


def test_a_request_refused_before_any_mip_is_not_retried_narrower(monkeypatch):
    asked = fake_planner(monkeypatch, certifies_at=None, mip_posed=False)
    out = api.plan("square")
    assert asked == [22.5] and not out.certified and out.wider_failures == []


def test_a_named_range_is_planned_alone(monkeypatch):
    asked = fake_planner(monkeypatch, certifies_at=None)
    out = api.plan("square", theta_deg=20.0)
    assert asked == [20.0] and out.theta_deg == 20.0 and out.wider_failures == []


def test_bad_input_is_an_input_error_before_any_planning(monkeypatch):
    asked = fake_planner(monkeypatch, certifies_at=22.5)
    with pytest.raises(InputError, match="no_such_object"):
        api.plan("no_such_object")
    with pytest.raises(InputError, match="r2d2"):
        api.plan("square", robot="r2d2")
    assert asked == []
