"""`verify_plan(first_failure=True)`, what the planner asks for an answer it may reject:
the reachability stops where the caging component first splits, and a plan that certifies
gets the same certificate as without it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from certgrasp_ros.verifier import verify_plan

PLANS = Path(__file__).resolve().parent / "data" / "plans"


def _verify(name: str, **options):
    plan = json.loads((PLANS / name).read_text())
    obj = plan["object"]
    pieces = [np.asarray(p) for p in (obj.get("pieces") or [obj["polygon"]])]
    return verify_plan(pieces, plan["finger_radius"], plan["waypoints"], **options)


def test_a_plan_whose_cage_splits_is_refused_at_the_split():
    # an answer the planner's MILP gave for rpg06 at ±15°; the verifier rejected it
    full = _verify("rpg06_splits.json")
    fast = _verify("rpg06_splits.json", first_failure=True)
    split = "the caging component splits at t = 1.89"
    assert not full.certified and full.reasons[0] == split and len(full.reasons) > 1
    assert not fast.certified and fast.reasons == [split]
    assert not fast.checks["unique_throughout"]
    assert fast.stats["cells"] < full.stats["cells"] / 2


@pytest.mark.parametrize("name", ["t_grasp.json", "square_pinwheel.json"])
def test_a_certified_plan_gets_the_same_certificate(name):
    full, fast = _verify(name).to_dict(), _verify(name, first_failure=True).to_dict()
    assert full["certified"] is True
    full.pop("verify_time_s"), fast.pop("verify_time_s")
    assert fast == full
