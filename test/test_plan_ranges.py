"""Which rotation ranges a request tries, and which answer it keeps (plain Python)."""

from __future__ import annotations

import pytest

from certgrasp_ros.errors import InputError
from certgrasp_ros.plan_ranges import WIDEST_FIRST, RangeOutcome, plan_widest, ranges_to_try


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


def fake_planner(certifies_at: float | None = None, mip_posed: bool = True):
    """A plan_range that certifies at and below `certifies_at`; records what it was asked."""
    asked: list[float] = []

    def plan_range(theta: float) -> RangeOutcome:
        asked.append(theta)
        ok = certifies_at is not None and theta <= certifies_at
        return RangeOutcome(ok, "" if ok else f"infeasible at {theta:g}", mip_posed,
                            payload=theta)

    return plan_range, asked


def test_the_widest_certified_range_is_kept_and_the_wider_failures_are_named():
    plan_range, asked = fake_planner(certifies_at=12.5)
    out = plan_widest(plan_range, [22.5, 17.5, 12.5, 7.5])
    assert out.certified and out.theta_deg == 12.5 and out.payload == 12.5
    assert asked == [22.5, 17.5, 12.5]  # nothing narrower once one certifies
    assert out.wider_failures == [{"theta_deg": 22.5, "reason": "infeasible at 22.5"},
                                  {"theta_deg": 17.5, "reason": "infeasible at 17.5"}]


def test_when_nothing_certifies_the_narrowest_answer_is_returned_with_the_others():
    plan_range, asked = fake_planner(certifies_at=None)
    out = plan_widest(plan_range, [22.5, 17.5, 12.5])
    assert not out.certified and out.theta_deg == 12.5 and asked == [22.5, 17.5, 12.5]
    assert out.reason == "infeasible at 12.5"
    assert [f["theta_deg"] for f in out.wider_failures] == [22.5, 17.5]


def test_a_request_refused_before_any_mip_is_not_retried_narrower():
    plan_range, asked = fake_planner(certifies_at=None, mip_posed=False)
    out = plan_widest(plan_range, [22.5, 17.5, 12.5])
    assert asked == [22.5] and not out.certified and out.wider_failures == []
